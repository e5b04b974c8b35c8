"""Hephaestos: a knowledge-based vision survey engine for welding robots.

From grey images of low-contrast steel to attributed straight lines
(:mod:`hephaestos.vision`), rule-based enhancement and hypotheses
(:mod:`hephaestos.engine`, rule bases in ``rules/``), checked against the
domain database (:mod:`hephaestos.domain_db`).
"""

__version__ = "0.1.0"
