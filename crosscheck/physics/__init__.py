"""The shared physics: atmosphere, apparent mass, loads, wind, inflation, the riser law,
geometry, energy and the deployment state.

Free of I/O and plotting.  Every backend takes its loads, its apparent-mass terms and its
initial state from here, so a disagreement between backends is a difference in mechanics,
never in physics.  One home for each formula:

- :mod:`.atmosphere`: ISA 1976 or a constant density;
- :mod:`.inflation`: the area fraction s(τ) (§10.1);
- :mod:`.wind`: w(y, t), ∂w/∂y, ∂w/∂t and the air-relative velocity (§10.3);
- :mod:`.apparent_mass`: a11, a22, a66 of the current area, and the Kirchhoff terms;
- :mod:`.loads`: the aerodynamic loads, the apparent-mass weight, the drag area and the
  point-mass law;
- :mod:`.riser`: the elastic law, its switching function, and the rigid riser's tension from
  B's Newton equation (§4, §10.2);
- :mod:`.energy`: the Jacobi function and its rate;
- :mod:`.geometry`: the chain's geometry, attitude and the output channels;
- :mod:`.deployment`: the ballistic phase and the state at line stretch;
- :mod:`.switching`: segments between switching instants.

The spatial model (MODEL.md §11), each formula in vector form, calling the planar modules'
scalar laws:

- :mod:`.frames`: vectors, rotations and unit quaternions, the planar embedding;
- :mod:`.spatial_wind`: w(r, t) with the profile's direction and the gust's cross component;
- :mod:`.spatial_apparent_mass`: M_a, I_a, their rates, the Munk moment, the Kirchhoff terms
  and the energy terms;
- :mod:`.spatial_loads`: the total angle of attack and the loads in vector form;
- :mod:`.spatial_riser`: the ball-joint riser (rigid and elastic, tension-only);
- :mod:`.spatial_energy`: the Jacobi function in three dimensions and its rate;
- :mod:`.spatial_deployment`: the 3-D ballistic phase and the state at line stretch.
"""

# first: importing crosscheck.integrate points numba's cache at this source's directory
# (crosscheck._kernel_cache) before any module below defines a cached kernel
from ..integrate import CACHE_DIRECTORY  # noqa: F401
from . import params
from .apparent_mass import kirchhoff_terms, parachute_diameter
from .atmosphere import density, isa_density
from .deployment import DeploymentState, ballistic_path, chain_state, deployment_state, prepare
from .geometry import angle_of_attack, derived_channels, minimal_from_maximal, wrap_angle
from .inflation import area_fraction
from .loads import (
    apparent_mass_weight,
    drag_area,
    parachute_aero,
    parachute_forces,
    parachute_loads,
    projectile_aero,
    projectile_loads,
)
from .riser import elastic_tension, tension_from_projectile
from .spatial_apparent_mass import kirchhoff_terms3, munk_moment
from .spatial_deployment import SpatialDeploymentState, spatial_deployment_state, spatial_prepare
from .spatial_loads import parachute_forces3, parachute_loads3, projectile_loads3
from .spatial_riser import elastic_riser_loads, tension_from_projectile3
from .wind import relative_velocity, wind

__all__ = [
    "params",
    "kirchhoff_terms",
    "parachute_diameter",
    "density",
    "isa_density",
    "DeploymentState",
    "ballistic_path",
    "chain_state",
    "deployment_state",
    "prepare",
    "angle_of_attack",
    "derived_channels",
    "minimal_from_maximal",
    "wrap_angle",
    "area_fraction",
    "apparent_mass_weight",
    "drag_area",
    "parachute_aero",
    "parachute_forces",
    "parachute_loads",
    "projectile_aero",
    "projectile_loads",
    "elastic_tension",
    "tension_from_projectile",
    "kirchhoff_terms3",
    "munk_moment",
    "SpatialDeploymentState",
    "spatial_deployment_state",
    "spatial_prepare",
    "parachute_forces3",
    "parachute_loads3",
    "projectile_loads3",
    "elastic_riser_loads",
    "tension_from_projectile3",
    "relative_velocity",
    "wind",
]
