"""The experiments\x27 own node executables (graph_host)."""
