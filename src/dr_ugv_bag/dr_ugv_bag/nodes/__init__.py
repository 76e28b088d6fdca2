"""The bag library\x27s node: the recorder."""
