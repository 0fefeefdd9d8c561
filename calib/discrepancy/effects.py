"""The library of candidate effects a base model may lack, and how each switches on in the rigs.

An :class:`Effect` is a model extension: its physical meaning, the parameter(s) it adds
(:class:`EffectParameter`: name, unit, physical range, "off" value, probe value for its
signature), how it depends on the condition variables, and the pure function
:meth:`Effect.rig_overrides` turning its parameter values at one condition into rig keys of
``yade_scripts/defaults/*.json``. Nothing here knows which effect is hidden in a data set.

>>> cohesion = EFFECTS["liquid_bridge_cohesion"]
>>> c = Condition("lift_m15", "cylinder_lift", {"moisture_pct": 15.0})
>>> cohesion.rig_overrides({"surface_energy_per_moisture_j_m2_pct": 0.002}, c)
{'adhesion_surface_energy_pp_j_m2': 0.03, 'adhesion_surface_energy_pw_j_m2': 0.03}
>>> effects_in({"static_friction": 0.5, "wall_friction_ratio": 0.6})[0].name
'wall_friction'
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from calib.discrepancy.model import (
    Condition,
    DiscrepancyError,
    Request,
    base_rig_overrides,
    rig_overrides,
)

__all__ = ["EFFECTS", "Effect", "EffectParameter", "base_model_values", "effects_in", "request_rig_overrides"]


@dataclass(frozen=True)
class EffectParameter:
    """A parameter an effect adds: physical range ``[low, high]``, ``off`` (effect absent), ``probe``."""

    name: str
    unit: str
    low: float
    high: float
    off: float
    probe: float
    doc: str = ""

    def __post_init__(self) -> None:
        if not self.low <= self.off <= self.high or not self.low <= self.probe <= self.high or self.probe == self.off:
            raise ValueError(f"effect parameter {self.name}: need low <= off, probe <= high and probe != off")

    @property
    def span(self) -> float:
        return self.high - self.low


@dataclass(frozen=True)
class Effect:
    """A candidate missing effect (see the module docstring)."""

    name: str
    meaning: str
    parameters: tuple[EffectParameter, ...]
    condition_dependence: str
    overrides: Callable[[Mapping[str, float], Condition], dict[str, Any]] = field(repr=False, compare=False)
    rigs: tuple[str, ...] = ()                 # rigs where it acts; () = every rig
    requires_variables: tuple[str, ...] = ()   # condition variables it depends on
    min_levels: int = 0                        # distinct levels of those variables it needs
    requires_values: tuple[str, ...] = ()      # base model-level values it reads (any one of each group)
    covers: tuple[str, ...] = ()               # base names that, calibrated, already are this effect
    requires_shape: str = ""                   # particle shape of the base model it extends ("": any)
    scale: Callable[[Mapping[str, float], Sequence[Condition]], tuple[EffectParameter, ...] | None] | None = field(
        default=None, repr=False, compare=False)   # range and probe for the case's particles (None: as listed)
    in_base: Callable[[Mapping[str, Any]], dict[str, float] | None] | None = field(
        default=None, repr=False, compare=False)   # its parameters' values in a base model's rig values (None: not set)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    def parameter(self, name: str) -> EffectParameter:
        return next(p for p in self.parameters if p.name == name)

    def off_values(self) -> dict[str, float]:
        return {p.name: p.off for p in self.parameters}

    def reference_values(self, base: Mapping[str, Any]) -> dict[str, float]:
        """Each parameter's value in the base model: a base value of the same name, else the value the
        base model's rig values imply (a material's size spread 0.8-1.2 is ``size_spread`` 0.2), else "off".

        ``base`` is what :func:`base_model_values` gives (or the base point alone).

        >>> EFFECTS["size_polydispersity"].reference_values({"size_ratio_min": 0.8, "size_ratio_max": 1.2})
        {'size_spread': 0.2}
        """
        implied = (self.in_base(base) if self.in_base is not None else None) or {}
        return {p.name: float(base[p.name]) if isinstance(base.get(p.name), (int, float))
                else float(implied.get(p.name, p.off))
                for p in self.parameters}

    def scaled(self, base: Mapping[str, float], conditions: Sequence[Condition]) -> Effect:
        """This effect with its range and probe set for the case's particles and conditions
        (where it has a scale rule and the base values it needs; else unchanged)."""
        parameters = self.scale(base, conditions) if self.scale is not None else None
        return self if parameters is None else replace(self, parameters=parameters)

    def rig_overrides(self, values: Mapping[str, float], condition: Condition) -> dict[str, Any]:
        """Rig keys this effect sets at ``condition`` (pure); ``values`` holds its parameters
        and the base model-level values it reads. ``{}`` where the effect does not act."""
        if self.rigs and condition.rig not in self.rigs:
            return {}
        missing = [p for p in self.parameter_names if p not in values]
        if missing:
            raise DiscrepancyError(f"effect {self.name}: no value for {', '.join(missing)}")
        return self.overrides(values, condition)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "meaning": self.meaning,
            "condition_dependence": self.condition_dependence,
            "rigs": list(self.rigs),
            "parameters": [asdict(p) for p in self.parameters],
        }


def _first(values: Mapping[str, float], names: Sequence[str], effect: str) -> float:
    for name in names:
        if name in values:
            return float(values[name])
    raise DiscrepancyError(f"effect {effect} needs the base value {' or '.join(names)} (a factor or a [model.fixed] "
                           "value)")


def _cohesion(values, condition):
    moisture = condition.variables.get("moisture_pct", 0.0)
    energy = float(values["surface_energy_per_moisture_j_m2_pct"]) * moisture
    return {"adhesion_surface_energy_pp_j_m2": energy, "adhesion_surface_energy_pw_j_m2": energy}


GRAVITY_M_S2 = 9.81


def _cohesion_scale(base, conditions):
    """Range and probe by the granular Bond number (pull-off 2 pi R gamma over weight): the
    surface energy of Bond number 1 is (2/3) R^2 rho g; probe Bond 0.5 and top of range Bond 5
    at the highest moisture measured. Needs sphere_radius_m and density_kg_m3 of the base."""
    if "sphere_radius_m" not in base or "density_kg_m3" not in base:
        return None
    moisture = max((c.variables.get("moisture_pct", 0.0) for c in conditions), default=0.0)
    if moisture <= 0:
        return None
    bond_one_j_m2 = 2.0 / 3.0 * float(base["sphere_radius_m"]) ** 2 * float(base["density_kg_m3"]) * GRAVITY_M_S2
    old = _LIBRARY_COHESION_PARAMETER
    return (replace(old, high=5.0 * bond_one_j_m2 / moisture, probe=0.5 * bond_one_j_m2 / moisture,
                    doc=old.doc + " (range: granular Bond number 0-5 at the highest moisture)"),)


def _rolling(values, condition):
    value = float(values["rolling_friction"])
    return {"rolling_friction_pp": value, "rolling_friction_pw": value}


#: spheres in the elongation candidate's rod: a fixed count, spread evenly over the rod's length, so the
#: shape changes continuously with the aspect ratio (one sphere at 1, three overlapping below 3, three
#: touching at 3, three parting above it); rods whose count follows the length change in whole spheres,
#: and a finite-difference Gauss-Newton sees no slope inside such a step (docs/discrepancy.md)
ELONGATION_ROD_SPHERES = 3


def _elongation(values, condition):
    aspect = float(values["aspect_ratio"])
    if aspect <= 1.0 + 1e-9:  # (closer to 1 the spacing underflows the rod template's sphere count)
        return {"shape": "sphere"}
    radius = _first(values, ("sphere_radius_m",), "particle_elongation")
    # the rod's end spheres touch its ends, so its centres span (aspect - 1) * 2 r; the rig's rod template
    # places round(span / (spacing * r)) + 1 spheres, i.e. ELONGATION_ROD_SPHERES at this spacing (in radii)
    spacing_radii = 2.0 * (aspect - 1.0) / (ELONGATION_ROD_SPHERES - 1)
    return {"shape": "rod", "rod_lengths_m": [aspect * 2.0 * radius], "rod_length_mass_fractions": [1.0],
            "rod_sphere_spacing": spacing_radii}


def _polydispersity_in_base(rig):
    if not all(isinstance(rig.get(k), (int, float)) for k in ("size_ratio_min", "size_ratio_max")):
        return None
    return {"size_spread": round((float(rig["size_ratio_max"]) - float(rig["size_ratio_min"])) / 2.0, 12)}


def _wall_friction_in_base(rig):
    pp, pw = rig.get("static_friction_pp"), rig.get("static_friction_pw")
    if not isinstance(pp, (int, float)) or not isinstance(pw, (int, float)) or pp <= 0:
        return None
    return {"wall_friction_ratio": float(pw) / float(pp)}


def _rolling_in_base(rig):
    value = rig.get("rolling_friction_pp")
    return {"rolling_friction": float(value)} if isinstance(value, (int, float)) else None


def _polydispersity(values, condition):
    spread = float(values["size_spread"])
    return {"size_ratio_min": 1.0 - spread, "size_ratio_max": 1.0 + spread}


def _wall_friction(values, condition):
    friction_pp = _first(values, ("static_friction", "static_friction_pp"), "wall_friction")
    return {"static_friction_pp": friction_pp, "static_friction_pw": float(values["wall_friction_ratio"]) * friction_pp}


def _breakage(values, condition):
    selection = float(values["breakage_selection_s_kg_j"])
    return {"breakage": "off"} if selection <= 0.0 else {"breakage": "on", "S_kg_J": selection}


_LIBRARY_COHESION_PARAMETER = EffectParameter(
    "surface_energy_per_moisture_j_m2_pct", "J/m^2 per % moisture", 0.0, 0.01, 0.0, 0.002,
    "DMT adhesion surface energy per percent moisture content")

_LIBRARY = (
    Effect(
        "liquid_bridge_cohesion",
        "liquid bridges between moist particles pull them together (capillary cohesion), "
        "steepening piles and making their flanks concave",
        (_LIBRARY_COHESION_PARAMETER,),
        "adhesion surface energy (particle-particle and particle-wall) proportional to moisture_pct",
        _cohesion, requires_variables=("moisture_pct",), min_levels=3, scale=_cohesion_scale,
        covers=("adhesion_surface_energy_j_m2", "adhesion_surface_energy_pp_j_m2",
                "surface_energy_per_moisture_j_m2_pct"),
    ),
    Effect(
        "rolling_resistance",
        "non-spherical, rough particles resist rolling; spheres without it roll away",
        (EffectParameter("rolling_friction", "1", 0.0, 0.3, 0.0, 0.1, "rolling friction coefficient (pp and pw)"),),
        "the same at every condition",
        _rolling, covers=("rolling_friction", "rolling_friction_pp", "rolling_friction_pw"), in_base=_rolling_in_base,
    ),
    Effect(
        "particle_elongation",
        "elongated particles (straw pieces) interlock; spheres flow more freely, more so when sheared fast",
        (EffectParameter("aspect_ratio", "1", 1.0, 5.0, 1.0, 3.0,
                         "rod length over rod diameter (rigid rod of three spheres spread evenly over its "
                         "length: touching at 3, parted by up to one sphere diameter at 5)"),),
        "the same particle shape at every condition; acts through the flow of each rig",
        _elongation, requires_values=("sphere_radius_m",), covers=("aspect_ratio", "rod_lengths_m", "shape"),
        requires_shape="sphere",
    ),
    Effect(
        "size_polydispersity",
        "a spread of particle sizes lets small particles fill the voids of large ones",
        (EffectParameter("size_spread", "1", 0.0, 0.5, 0.0, 0.3, "half-width of the uniform size factor around 1"),),
        "the same size distribution at every condition",
        _polydispersity, covers=("size_spread", "size_ratio_min", "size_ratio_max"), in_base=_polydispersity_in_base,
    ),
    Effect(
        "wall_friction",
        "particle-wall friction differs from particle-particle friction (smooth steel or acrylic walls)",
        (EffectParameter("wall_friction_ratio", "1", 0.2, 2.0, 1.0, 0.6, "static_friction_pw / static_friction_pp"),),
        "the same at every condition; matters where walls carry the load (plates, drum walls)",
        _wall_friction, requires_values=("static_friction", "static_friction_pp"),
        covers=("static_friction_pw", "wall_friction_ratio"), in_base=_wall_friction_in_base,
    ),
    Effect(
        "breakage",
        "particles break under impact or crushing, making fines that change the flow",
        (EffectParameter("breakage_selection_s_kg_j", "kg/J", 0.0, 0.02, 0.0, 0.0043,
                         "Ab-T10 selection-function coefficient S"),),
        "only where particles are loaded hard enough to break: simulated in the impact and crusher rigs only",
        _breakage, rigs=("impact", "crusher"), covers=("S_kg_J", "breakage_selection_s_kg_j"),
    ),
)

#: every candidate effect by name, in a fixed order (the ranking does not depend on it)
EFFECTS: dict[str, Effect] = {effect.name: effect for effect in _LIBRARY}


def base_model_values(point: Mapping[str, float], material_params: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """What the base model is at ``point``: the material's rig values, then the point's rig keys
    (tied pairs expanded), then the point's own names; each candidate's signature starts from here.

    >>> base_model_values({"static_friction": 0.5},
    ...                   {"size_ratio_min": 0.8, "size_ratio_max": 1.2})["static_friction_pw"]
    0.5
    """
    return {**dict(material_params or {}), **base_rig_overrides(point), **dict(point)}


def effects_in(params: Mapping[str, float], library: Mapping[str, Effect] = EFFECTS) -> tuple[Effect, ...]:
    """The effects switched on in a request: those whose parameters appear in ``params``."""
    return tuple(e for e in library.values() if any(p in params for p in e.parameter_names))


def request_rig_overrides(request: Request, library: Mapping[str, Effect] = EFFECTS) -> dict[str, Any]:
    """The rig keys one request sets (base values and its effects): what a rig adapter applies."""
    return rig_overrides(request.params, request.condition, effects_in(request.params, library))
