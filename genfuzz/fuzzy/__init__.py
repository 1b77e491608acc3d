"""Fuzzy approximators: triangular partitions, grid rule bases, adaptive systems.

Nothing here knows about robots: a fuzzy system maps an input vector to
outputs through rules, and adapts its consequents. A :class:`Structure`
groups the inputs and outputs of an approximator into fuzzy systems (the
paper's single tensor-product system, or one per joint neighbourhood);
:class:`FuzzyApproximator` holds and runs them.
"""

from .approximator import FuzzyApproximator
from .consequents import PROJECTIONS, ConsequentTable
from .partition import THREE_SET_NAMES, TriangularPartition
from .rule_base import RuleBase
from .structure import (
    DEFAULT_MEMORY_BUDGET,
    STRUCTURES,
    Approximation,
    Group,
    Structure,
)
from .system import Activation, FuzzySystem

__all__ = [
    "DEFAULT_MEMORY_BUDGET",
    "PROJECTIONS",
    "STRUCTURES",
    "THREE_SET_NAMES",
    "Activation",
    "Approximation",
    "ConsequentTable",
    "FuzzyApproximator",
    "FuzzySystem",
    "Group",
    "RuleBase",
    "Structure",
    "TriangularPartition",
]
