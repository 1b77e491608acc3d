"""Fuzzy approximators: triangular partitions, grid rule bases, adaptive systems.

Nothing here knows about robots: a fuzzy system maps an input vector to
outputs through rules, and adapts its consequents.
"""

from .consequents import DENSE_LIMIT, PROJECTIONS, ConsequentTable
from .partition import THREE_SET_NAMES, TriangularPartition
from .rule_base import RuleBase
from .system import Activation, FuzzySystem

__all__ = [
    "DENSE_LIMIT",
    "PROJECTIONS",
    "THREE_SET_NAMES",
    "Activation",
    "ConsequentTable",
    "FuzzySystem",
    "RuleBase",
    "TriangularPartition",
]
