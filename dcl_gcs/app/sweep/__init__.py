"""`dcl-gcs sweep`: the paper's experiments as many seeded trials, run on Dask.

experiments  which points (scenario family, gains) and seeds each figure needs (pure)
work         one task: a batch of trials of one point and one method, run vectorised
runner       Dask: a LocalCluster or a running scheduler, tasks, a progress bar
table        the results tables (CSV), sorted so the same seeds give the same bytes
figures      one PNG per experiment, median line and interquartile band
report       REPORT.md: each claim of the paper, supported or not, with the numbers
"""

from dcl_gcs.errors import DclError


class SweepError(DclError):
    """A sweep cannot run: the Dask scheduler is unreachable or a task failed."""
