"""The bundled vehicles, one folder each (``<name>/<name>.xml`` and its ``README.md``).

Installed as the data package ``auv_mj.models``; :mod:`auv_mj.bundled` finds it.
"""
