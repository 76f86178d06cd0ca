"""The ``swarm-ta`` command line: the top layer, above ``swarm_ta_env`` (the simulator),
``agents`` (the policies) and ``benchmarks`` (experiments, the paper reproduction, ``bench``).

Nothing below imports this package; it names each subcommand's module in one table
(:data:`swarm_ta_cli.cli.COMMANDS`) and imports it only when that subcommand runs.
"""
