"""``reparto batch``: many seeded runs of missions on Ray, graded by ground truth.

:mod:`.spec` (the batch file), :mod:`.grade` (ground-truth grades),
:mod:`.worker` (the long-lived run worker), :mod:`.engine` (scheduling and
faults on Ray: :func:`run_batch`), :mod:`.results` (tables and summary),
:mod:`.report` (report.html).
"""
