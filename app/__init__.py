"""mmplan's HTTP service, CLI and packaging: JSON in, the planner core's problem spec out, and back.

Nothing here plans: :mod:`app.convert` translates between the JSON schema and
:mod:`solver.problem` / :mod:`solver.result`, :mod:`app.workers` runs the core in worker
processes and :mod:`app.main` serves it.
"""

__version__ = "0.1.0"
