"""The evaluation of mmplan, apart from the planner core and the service image.

The random task generator (``generate``), the arm-only IK it uses (``ik``), the seed's baselines
(``baselines``), the execution replay (``execution``), the independent re-check (``recheck``) and
the report against the seed's figures (``report``). Installed with the ``eval`` extra
(``pip install -e '.[eval]'``, which brings matplotlib); nothing under ``solver/`` or ``app/``
imports it, except the CLI's ``mmplan report``.
"""
