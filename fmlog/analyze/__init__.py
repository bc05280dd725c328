"""fmlog.analyze: evaluation recordings -> the paper's tables and figures (Polars, matplotlib).

The last stage of the data flow: `load_eval` reads the `/metrics` rows of stage "eval" that
`fmlog eval` recorded, `success_table` / `time_table` compute Tables I-III, `with_paper` puts the
paper's numbers (shipped in `fmlog/analyze/reference/`) beside ours, `ordering_check` tests the
target ordering of initializers with paired tests (`paired_tests`: exact McNemar; `stats`: Wilson
intervals), and `build_report` / `write_report` render Markdown, Parquet, CSV
and PNG (`fmlog tables EVAL_DIR`). This package and `fmlog.record.read` are the only importers of polars.
"""

from fmlog.analyze.load import GROUPS, INITS, PAPER_METHOD, dedup, load_eval  # noqa: F401
from fmlog.analyze.ordering import OrderingResult, ordering_check  # noqa: F401
from fmlog.analyze.paired import paired_test, paired_tests  # noqa: F401
from fmlog.analyze.stats import mcnemar_exact, wilson_interval  # noqa: F401
from fmlog.analyze.reference import paper_success, paper_times, with_paper  # noqa: F401
from fmlog.analyze.report import Report, build_report, write_report  # noqa: F401
from fmlog.analyze.tables import SuccessTable, success_table, time_table  # noqa: F401

__all__ = ["load_eval", "dedup", "success_table", "time_table", "SuccessTable", "with_paper", "paper_success",
           "paper_times", "ordering_check", "OrderingResult", "build_report", "write_report", "Report",
           "INITS", "GROUPS", "PAPER_METHOD", "paired_test", "paired_tests", "mcnemar_exact", "wilson_interval"]
