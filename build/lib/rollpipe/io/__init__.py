"""File I/O: run files (RUN_FORMAT.md), artifacts (OUTPUT_FORMAT.md), atomic writes."""
