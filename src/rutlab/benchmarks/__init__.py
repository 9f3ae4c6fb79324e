"""Throughput benchmarks behind ``rutlab bench`` (they report figures, never assert a time)."""
