"""Scenario files: read, validated and typed; no runtime object is built here.

- :mod:`~auv_mj.scenario.values`: number, angle and integer parsing, the annotated field types;
- :mod:`~auv_mj.scenario.errors`: :class:`~auv_mj.scenario.errors.ScenarioError` and the
  translation of pydantic's errors into it (file, dotted key, what was expected);
- :mod:`~auv_mj.scenario.schema`: the top-level ``Scenario`` and the run's sections;
  :mod:`~auv_mj.scenario.world`: the vehicle, disturbance and sensor sections (``*Spec``);
- :mod:`~auv_mj.scenario.search_space`: the ``tune.space`` / ``--space`` syntax;
- :mod:`~auv_mj.scenario.randomize`: the ``randomize`` section, drawn per seed;
- :mod:`~auv_mj.scenario.loader`: YAML files, ``--set`` overrides, ``load_scenario``;
- :mod:`~auv_mj.scenario.selection`: which controller entries a ``--controller`` names;
- :mod:`~auv_mj.scenario.docs`: generates docs/scenarios.md and docs/controllers.md.

It imports :mod:`auv_mj.limits`, :mod:`auv_mj.bundled`, :mod:`auv_mj.streams`,
``controllers`` (the registry), pydantic, yaml and numpy; never the physics, a run, the
compiled code, outputs, studies or the CLI (tests/repository/test_layering.py).
"""
