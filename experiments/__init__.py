"""Scripts that regenerate the paper's tables and figures, benchmarks, and the ``momtsp`` CLI."""
