"""Controllers for swarm-ta-env: the paper's rule-based EE algorithms (and learned policies),
all behind one interface (:class:`agents.base.Policy`), made by name with :func:`make_policy`."""
