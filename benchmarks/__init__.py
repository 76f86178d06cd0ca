"""Benchmarks and the paper reproduction of swarm-ta-env."""
