"""The shared physics: atmosphere, apparent mass, loads, geometry and the deployment state.

Free of I/O and plotting.  Every backend takes its loads and initial state from here, so a
disagreement between backends is a difference in mechanics, never in physics.
"""

from . import params
from .apparent_mass import apparent_mass, parachute_diameter
from .atmosphere import density, isa_density
from .deployment import DeploymentState, ballistic_path, chain_state, deployment_state
from .geometry import angle_of_attack, derived_channels, minimal_from_maximal, wrap_angle
from .loads import (
    apparent_mass_weight,
    parachute_aero,
    parachute_nongravity,
    projectile_aero,
    projectile_nongravity,
)

__all__ = [
    "params",
    "apparent_mass",
    "parachute_diameter",
    "density",
    "isa_density",
    "DeploymentState",
    "ballistic_path",
    "chain_state",
    "deployment_state",
    "angle_of_attack",
    "derived_channels",
    "minimal_from_maximal",
    "wrap_angle",
    "apparent_mass_weight",
    "parachute_aero",
    "parachute_nongravity",
    "projectile_aero",
    "projectile_nongravity",
]
