"""The result directory (VTU/PVD frames, CSV curves, PNG figures, summary.json), written
atomically, and its readers."""

from .atomic import atomic_path, write_text, write_with
from .results import ResultDirectoryError, ResultWriter, merge_case_curves, prepare_directory, read_csv

__all__ = ["ResultDirectoryError", "ResultWriter", "atomic_path", "merge_case_curves", "prepare_directory", "read_csv",
           "write_text", "write_with"]
