"""Assessment tools for recorded runs (paper Sec. 5): run summaries and comparisons."""
