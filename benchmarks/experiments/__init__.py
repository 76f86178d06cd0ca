"""Reproduction of the paper's experiments: declarative definitions, resumable sweeps
(local processes or a Dask cluster), figures and the report (``swarm-ta experiment``,
``swarm-ta reproduce``, ``swarm-ta report``)."""
