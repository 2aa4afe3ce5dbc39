"""The bundled scenarios (``<name>.yaml``) and the league's tasks (``league/``).

Installed as the data package ``auv_mj.scenarios``; :mod:`auv_mj.bundled` finds it.
"""
