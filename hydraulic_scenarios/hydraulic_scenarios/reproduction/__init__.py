"""Per-source reproduction runs and the doc blocks rendered from their metrics.json."""
