"""``auv-mj list``: the vehicles, controllers and scenarios this installation knows."""

from __future__ import annotations

import argparse
from pathlib import Path

from auv_mj import bundled
from auv_mj.cli.common import EXIT_OK
from auv_mj.scenario.loader import list_scenarios
from controllers.base import available_controllers


def _vehicle_actuators(path: Path) -> str:
    """Thruster count and un-actuated DOFs of a vehicle file, or why it cannot be read."""
    import mujoco

    from auv_mj.physics.thrusters import ThrusterError, describe_model

    try:
        return describe_model(mujoco.MjModel.from_xml_path(str(path)))
    except (ValueError, ThrusterError) as exc:
        return f"(cannot read: {exc})"


def list_command(args: argparse.Namespace) -> int:
    """Print every vehicle (with its actuators), controller and scenario."""
    print("vehicles:")
    for name, path in bundled.vehicles():
        print(f"  {name:<28} {_vehicle_actuators(path)}  [{path}]")
    print("controllers:")
    for name in available_controllers():
        print(f"  {name}")
    print("scenarios:")
    for name, desc, path in list_scenarios(bundled.SCENARIOS_DIR):
        print(f"  {name:<28} {desc}  [{path.name}]")
    print(f"league tasks (auv-mj league {bundled.LEAGUE_DIR}):")
    for name, desc, path in list_scenarios(bundled.LEAGUE_DIR):
        print(f"  {name:<28} {desc}  [{path.name}]")
    return EXIT_OK
