"""Live viewer: the bench as Foxglove channels and a self-contained page (issue 13).

Pure parts (no rclpy): :mod:`.scene` (the 3-D bench), :mod:`.decimate`,
:mod:`.playback` (bag timing), :mod:`.feed` (messages -> channel payloads);
:mod:`.server` wraps the Foxglove SDK's WebSocket server and the page's HTTP server.
"""
