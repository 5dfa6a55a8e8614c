"""The physics, pointwise: strain energies, degradation functions, parameters."""
from .degradation import DEGRADATIONS, KINETICS, MASSES, DegradationSet, Kinetic, MassTreatment
from .energies import ENERGIES, StrainEnergy
from .parameters import (
    MODEL_PARAMETERS,
    ModelParameters,
    ParameterError,
    ParamSpec,
    Physics,
    StabilityLimits,
    beeman_stability_constant,
    delta_y_from_load,
    sqrt_w_integral,
    uniaxial_energy_density,
)

__all__ = [
    "DEGRADATIONS",
    "KINETICS",
    "MASSES",
    "MassTreatment",
    "ENERGIES",
    "DegradationSet",
    "Kinetic",
    "StrainEnergy",
    "MODEL_PARAMETERS",
    "ModelParameters",
    "ParameterError",
    "ParamSpec",
    "Physics",
    "StabilityLimits",
    "beeman_stability_constant",
    "delta_y_from_load",
    "sqrt_w_integral",
    "uniaxial_energy_density",
]
