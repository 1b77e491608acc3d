"""What a run leaves behind: CSV, JSON and figures."""

from .figures import adaptation_figure, error_comparison_figure, tracking_figure
from .files import atomic_open, jsonable, read_result_csv, write_json, write_result_csv

__all__ = [
    "adaptation_figure",
    "atomic_open",
    "error_comparison_figure",
    "jsonable",
    "read_result_csv",
    "tracking_figure",
    "write_json",
    "write_result_csv",
]
