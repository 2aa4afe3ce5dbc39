"""The league: every controller on every task of a directory, tuned alike, judged alike.

``auv-mj league scenarios/league --tune-trials 30 --tune-seeds 1000 --seeds 0:20``
runs one protocol for every entrant (a controller entry of a task file) of every task
(``*.yaml``, sorted by file name):

1. **Tuning.** Each entrant whose entry declares a search space (``tune: {space: [...]}``,
   the ``auv-mj tune --space`` syntax) is tuned by :func:`auv_mj.studies.tune.tune` with the same
   budget: ``--tune-trials`` trials, each run at every ``--tune-seeds`` seed over the
   task's full horizon, scored by the league's own criterion (:mod:`auv_mj.studies.criteria`).
   Each entrant's sampler has its own seed, derived from ``--seed`` (the league's) and the
   task and label, so no two entrants start from the same random trials; entries that are
   identical but for their label are one entrant and share one tuning. An entry without
   ``tune:`` is evaluated as written (an extra, labelled entrant such as the paper's
   printed gains). The tuned values are kept under ``<out>/tuning/`` and reused by a rerun
   into the same directory (same task, space, budget, seeds and criterion).
2. **Evaluation.** Every entrant, with its tuned values, runs at every ``--seeds`` seed,
   which must be disjoint from the tuning seeds. A task's ``randomize:`` section draws a
   new instance per seed (start pose, disturbance phases, plant mismatch, current
   direction), the same instance for every entrant: the runs are paired by seed. A task
   without any random element runs once (unless ``--all-seeds``). Every run is stored as
   it finishes under ``<out>/runs/``; ``--resume`` reuses them.
3. **Verdict.** Per task, over the seeds: e_f pos/ang, IAE pos/ang, control energy, thrust
   total variation per thruster, saturation share, the criterion, each with a 95 %
   Student-t interval, and the envelope-kept and failure shares with Wilson intervals.
   Entrants are compared pairwise by a paired t-test of the per-seed log10 criterion
   (a ratio; a failed run costs :data:`auv_mj.studies.criteria.FAILURE_COST`), Holm-corrected over
   the task's pairs at ``--alpha``; each entrant's rank group runs from 1 + (entrants
   significantly better) to n - (entrants significantly worse), so entrants the data
   cannot separate share places (``"2-4"``). The overall ranking does the same over every
   (task, seed) pair. A Pareto table and figure (accuracy vs effort) and the tuning
   curves (best criterion vs trial) complete it.

Outputs (``--out``, written by :mod:`auv_mj.studies.league.outputs`): ``league.md``,
``league.csv`` (one row per task and entrant), ``league.json`` (``protocol``, ``tuning``,
``comparisons``, every task's runs and table, ``ranking``), and the figures ``league.png``,
``league_pareto.png`` and
``league_tuning.png`` (unless ``--no-figure``). The text outputs are rewritten after every
task, so an interrupted league keeps what it finished.

Per run, ``e_f pos`` is the largest e_f of x, y, z (m) and ``e_f ang`` that of phi, theta,
psi (rad); ``IAE pos``/``IAE ang`` sum the three IAEs (m s, rad s). A DOF the vehicle's
thrusters cannot produce (the standard BlueROV2's pitch) is left out of these figures and
of the criterion: no controller commands it.
"""
