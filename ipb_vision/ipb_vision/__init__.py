"""Camera tracking of the cart and pendulum markers and vision-vs-encoder comparison."""
