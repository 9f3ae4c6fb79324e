"""Core: errors, validated configuration, atomic I/O, progress reporting."""
