"""Studies: each turns a config into runs and results. ``paper`` holds the paper's own two."""
