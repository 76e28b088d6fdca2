"""Dual-rate wheel-speed control (fast PI, IC, MBDR), lifting, DR frequency response, QFT."""
