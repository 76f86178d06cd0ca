"""One module per ``swarm-ta`` subcommand: ``swarm_ta_cli.commands.<name>``.

Every module has the same hook, ``register(sub) -> argparse.ArgumentParser``: it adds the
subcommand's parser to ``sub`` (options from :mod:`swarm_ta_cli.options` where shared) and sets
``func(args) -> int``. Handlers import their heavy work when they run. Library packages
(``swarm_ta_env``, ``agents``, ``benchmarks``) never import from here.
"""
