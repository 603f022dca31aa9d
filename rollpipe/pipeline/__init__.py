"""The one place that reads runs, calls stages in the configured order, writes artifacts.

- :mod:`~rollpipe.pipeline.outcomes`: what a batch reports (run, group, batch outcomes,
  the progress callback);
- :mod:`~rollpipe.pipeline.cache`: stage keys, freshness, fitted objects beside artifacts;
- :mod:`~rollpipe.pipeline.loop`: the one stage loop (reuse or compute, write, draw);
- :mod:`~rollpipe.pipeline.runs` / :mod:`~rollpipe.pipeline.groups`: run-level stages
  over a run, group-level stages over a series or campaign, both through the loop;
- :mod:`~rollpipe.pipeline.failures`: one classification of a failure (input / internal);
- :mod:`~rollpipe.pipeline.pool`: worker processes that survive a dying worker;
- :mod:`~rollpipe.pipeline.rowfiles`: per-run verdict-row files, merged at the end;
- :mod:`~rollpipe.pipeline.site`: the HTML report of a whole output folder, from disk;
- :mod:`~rollpipe.pipeline.batch`: the batch (executor, groups, verdicts, report), one
  run with its row file (``run_one``) and the merge of row files (``merge_outputs``).
"""

from rollpipe.pipeline.batch import find_runs, merge_outputs, run_one, run_pipeline
from rollpipe.pipeline.groups import process_groups
from rollpipe.pipeline.outcomes import GroupOutcome, PipelineReport, ProgressFn, RunOutcome
from rollpipe.pipeline.runs import process_run
from rollpipe.pipeline.site import write_html_report

__all__ = [
    "GroupOutcome",
    "PipelineReport",
    "ProgressFn",
    "RunOutcome",
    "find_runs",
    "merge_outputs",
    "process_groups",
    "process_run",
    "run_one",
    "run_pipeline",
    "write_html_report",
]
