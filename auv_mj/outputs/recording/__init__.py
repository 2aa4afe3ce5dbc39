"""Rerun ``.rrd`` recordings of closed-loop runs (docs/recordings.md), one job per module:

- :mod:`~auv_mj.outputs.recording.paths`: the timeline and every entity path, defined once
  (the entity tree), used by the recorder and the layout alike;
- :mod:`~auv_mj.outputs.recording.file`: :class:`~auv_mj.outputs.recording.file.Recording`,
  one ``.rrd`` file, its worker thread and the layouts it sends;
- :mod:`~auv_mj.outputs.recording.run_recorder`: the per-run streamer, one run's arrays
  sent block by block;
- :mod:`~auv_mj.outputs.recording.layout`: the viewer layout (blueprint) from the runs' plans;
- :mod:`~auv_mj.outputs.recording.columns`: Arrow columns for ``send_columns``, built from numpy;
- :mod:`~auv_mj.outputs.recording.geometry`: the hull from the MJCF, attitude quaternions,
  path strips;
- :mod:`~auv_mj.outputs.recording.events`: what the event log says, and when.

Importing the package imports none of them (Rerun takes ~1 s to import).
"""
