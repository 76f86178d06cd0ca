"""The report's "Before training: the analytic answer" section: for each scenario, paper weight
and neighbourhood model, what one robot leaving the consensus gains the team and what the
individual, team and difference rewards pay it (:mod:`swarm_ta_env.pareto.deviation`; pure
mathematics on f and g, the same for every results folder)."""

from __future__ import annotations

from benchmarks.experiments.report_blocks import Block

REPORT_WS = (0.2, 0.5, 0.8)  # the paper's cells; ``swarm-ta deviation`` adds w = 0 and 1


def deviation_blocks(n_robots: int = 20) -> list[Block]:
    """The section's blocks: a heading, one paragraph and the table (about 10 s to compute)."""
    from swarm_ta_env.pareto.deviation import deviation_table, expected_in_range, markdown_table

    rows = deviation_table(ws=REPORT_WS, n_robots=n_robots)
    k = expected_in_range(n_robots)
    return [Block("h2", "Before training: the analytic answer"),
            Block("p", f"N = {n_robots} robots, Pi_n = (1-w) f(x_n) + w g(xbar_n). Every robot starts at the "
                       "consensus x_c = argmax (1-w) f + w g; one robot moves to x'. The rewards' team "
                       "objective G = sum_m Pi_m changes by Delta G = (1-w) [f(x') - f(x_c)] + w k "
                       "[g(x_c + (x'-x_c)/k) - g(x_c)] (k robots hear the mover, itself included: k = N "
                       "well-mixed, where G is the metric F; k = 1 + (N-1) pi r^2 / A = "
                       f"{k:.2f} local, where 'F' gives the metric's own change); the team reward pays the "
                       "mover Delta G / N, "
                       "the difference reward Delta G (G_{-n} does not depend on x_n), the individual "
                       "reward Delta Pi_n = (1-w) [f(x') - f(x_c)] + w [g(x_c + (x'-x_c)/k) - g(x_c)]. "
                       "'Walled in': no step of at most delta raises G. The optimal split is the best "
                       "two-group allocation of F, beside F*(w) of the exact front; 'stable, individual' "
                       "asks whether a robot gains Pi_n by switching genome; the Nash split is the best "
                       "allocation (<= 2 genomes) where no robot gains Pi_n by any move. Totals are sums "
                       "over robots; individual and team payments are per robot. `swarm-ta deviation` "
                       "prints this table (also for w = 0 and 1, with --json)."),
            Block("md", markdown_table(rows))]
