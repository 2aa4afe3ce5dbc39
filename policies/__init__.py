"""The shipped trained policies (``*.npz``, the format in :mod:`controllers.policy`).

Installed as the data package ``auv_mj.policies``, so that a league task naming
``policies/<file>.npz`` finds it in a wheel install as in a checkout.
"""
