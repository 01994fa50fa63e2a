"""Launch files, MCAP recorder, bag tools and the ipb command."""
