"""File I/O: run files (docs/RUN_FORMAT.md), artifacts (docs/OUTPUT_FORMAT.md), atomic writes."""
