"""Dual-rate wheel-speed control core (fast PI, inferential, MBDR), lifting, dual-rate frequency response and QFT; wheel controller node."""
