"""What a run leaves behind: CSV, JSON and figures."""

from .figures import adaptation_figure, error_comparison_figure, tracking_figure
from .files import atomic_open, jsonable, read_csv, write_csv, write_json

__all__ = [
    "adaptation_figure",
    "atomic_open",
    "error_comparison_figure",
    "jsonable",
    "read_csv",
    "tracking_figure",
    "write_csv",
    "write_json",
]
