"""Physical parameters of the balloon system, as frozen dataclasses.

Every field is in SI units, stated once in its metadata (``quantity``), from
which the FMU variable units are taken too. Values the paper gives
are marked (paper); the others are chosen and their source is in docs/model.md.
Constructing a dataclass with an invalid value raises ParameterError naming
every bad field, its value and the allowed range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, Literal

from .errors import ParameterError

TetherModel = Literal["rigid", "elastic"]
TETHER_MODELS: tuple[str, ...] = ("rigid", "elastic")


@dataclass(frozen=True)
class Bounds:
    """The values a number may take: low < value (``low_open``) or low <= value, likewise for high."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False

    def describe(self) -> str:
        """'> 0', '>= 0', 'in [0, 1)', ..."""
        if self.high is None:
            return f"{'>' if self.low_open else '>='} {self.low:g}"
        if self.low is None:
            return f"{'<' if self.high_open else '<='} {self.high:g}"
        return f"in {'(' if self.low_open else '['}{self.low:g}, {self.high:g}{')' if self.high_open else ']'}"

    def admits(self, value: float) -> bool:
        """True if the finite number ``value`` lies within the bounds."""
        if self.low is not None and (value < self.low or (self.low_open and value == self.low)):
            return False
        return not (self.high is not None and (value > self.high or (self.high_open and value == self.high)))


POSITIVE = Bounds(0.0, low_open=True)
NON_NEGATIVE = Bounds(0.0)


def quantity(default: object, unit: str, doc: str, bounds: Bounds | None = None) -> object:
    """A dataclass field with its SI unit, meaning and allowed range in the metadata (the one statement of each).

    The range is checked by ``bound_problems`` and declared as min/max on the FMU variable.
    """
    return field(default=default, metadata={"unit": unit, "doc": doc, "bounds": bounds})


def quantity_fields(defaults: object, names: tuple[str, ...] | None = None) -> list[Any]:
    """The fields of parameter dataclass ``defaults`` declared with ``quantity``/``required`` (a unit in their
    metadata), restricted to ``names`` if given: the ones an FMU declares as parameters."""
    return [f for f in fields(defaults) if "unit" in f.metadata and (names is None or f.name in names)]


def required(unit: str, doc: str, bounds: Bounds | None = None) -> object:
    """A dataclass field without default, with its SI unit, meaning and allowed range in the metadata."""
    return field(metadata={"unit": unit, "doc": doc, "bounds": bounds})


def bound_problems(obj: object) -> list[str]:
    """One message per field of the dataclass ``obj`` whose value is not a finite number within its bounds."""
    problems = []
    for f in fields(obj):
        bounds = f.metadata.get("bounds")
        if bounds is None:
            continue
        value = getattr(obj, f.name)
        try:
            number = float(value)
        except (TypeError, ValueError):
            number = math.nan
        if isinstance(value, bool) or not math.isfinite(number) or not bounds.admits(number):
            problems.append(f"{type(obj).__name__}.{f.name} = {value!r}: must be a finite number {bounds.describe()}")
    return problems


def raise_if_problems(problems: list[str]) -> None:
    """Raise ParameterError listing ``problems`` if there are any."""
    if problems:
        raise ParameterError(problems)


@dataclass(frozen=True)
class Environment:
    """Atmosphere and gravity at the operating site."""

    name: str
    rho_air: float = required("kg/m3", "density of the atmosphere", POSITIVE)
    rho_gas: float = required("kg/m3", "density of the lifting gas inside the envelope", POSITIVE)
    g: float = required("m/s2", "gravitational acceleration", POSITIVE)
    temperature: float = required("K", "ambient (and gas) temperature", POSITIVE)
    pressure: float = required("Pa", "ambient pressure", POSITIVE)

    def __post_init__(self) -> None:
        problems = bound_problems(self)
        if not problems and self.rho_gas >= self.rho_air:
            problems.append(
                f"Environment.rho_gas = {self.rho_gas!r}: must be < rho_air = {self.rho_air!r} "
                "(the gas must be lighter than the atmosphere)"
            )
        raise_if_problems(problems)


#: The Environment fields the FMUs take as parameters env.* (temperature and pressure only set rho_gas).
ENV_FIELDS: tuple[str, ...] = ("rho_air", "rho_gas", "g")


#: The molar gas constant R [J/(mol K)] (CODATA, exact since 2019).
GAS_CONSTANT = 8.314462618
#: Molar mass of helium [kg/mol] (IUPAC standard atomic weight 4.002602).
HELIUM_MOLAR_MASS = 4.002602e-3
#: Mean molar mass of the Martian atmosphere [kg/mol] (NASA Mars Fact Sheet: 43.34 g/mol; 95 % CO2).
MARS_AIR_MOLAR_MASS = 43.34e-3


def ideal_gas_density(pressure: float, temperature: float, molar_mass: float) -> float:
    """Ideal-gas density rho = p M / (R T) [kg/m^3] at ``pressure`` [Pa], ``temperature`` [K], molar mass [kg/mol]."""
    return pressure * molar_mass / (GAS_CONSTANT * temperature)


def helium_density(pressure: float, temperature: float) -> float:
    """Ideal-gas density of helium [kg/m^3] at ``pressure`` [Pa] and ``temperature`` [K]."""
    return ideal_gas_density(pressure, temperature, HELIUM_MOLAR_MASS)


#: Laboratory on Earth (the paper's CAST arena): air at 20 degC, 1 atm.
EARTH_LAB = Environment(
    name="earth_lab",
    rho_air=1.2,
    rho_gas=helium_density(101325.0, 293.15),
    g=9.81,
    temperature=293.15,
    pressure=101325.0,
)

#: Mars surface, mean conditions (NASA Mars Fact Sheet: surface pressure 6.36 mbar, mean temperature about
#: 210 K, gravity 3.71 m/s^2): the atmosphere and the helium both ideal gases at that pressure and temperature.
MARS = Environment(
    name="mars",
    rho_air=ideal_gas_density(636.0, 210.0, MARS_AIR_MOLAR_MASS),
    rho_gas=helium_density(636.0, 210.0),
    g=3.711,
    temperature=210.0,
    pressure=636.0,
)

ENVIRONMENTS: dict[str, Environment] = {env.name: env for env in (EARTH_LAB, MARS)}


def environment(name: str) -> Environment:
    """Return the environment preset called ``name`` ('earth_lab' or 'mars')."""
    try:
        return ENVIRONMENTS[name]
    except KeyError:
        raise ParameterError(
            [f"environment = {name!r}: unknown preset, allowed: {', '.join(sorted(ENVIRONMENTS))}"]
        ) from None


@dataclass(frozen=True)
class BalloonParams:
    """The envelope: a sphere whose centre of volume is its centre of mass."""

    mass: float = quantity(3.6, "kg", "structural (empty) mass m_B (paper)", POSITIVE)
    diameter: float = quantity(2.2, "m", "envelope diameter (paper)", POSITIVE)
    drag_coefficient: float = quantity(0.47, "1", "sphere drag coefficient, Re 1e3..2e5", NON_NEGATIVE)
    added_mass_coefficient: float = quantity(0.5, "1", "added mass / displaced air mass (potential-flow sphere)", NON_NEGATIVE)
    rotational_damping: float = quantity(0.1, "N.m.s/rad", "aerodynamic torque per body rate (chosen)", NON_NEGATIVE)

    def __post_init__(self) -> None:
        problems = bound_problems(self)
        raise_if_problems(problems)

    @property
    def radius(self) -> float:
        """Envelope radius R = d/2 [m]."""
        return 0.5 * self.diameter

    @property
    def volume(self) -> float:
        """Envelope volume V_B = pi d^3 / 6 [m^3]."""
        return math.pi * self.diameter**3 / 6.0

    @property
    def frontal_area(self) -> float:
        """Drag reference area pi R^2 [m^2]."""
        return math.pi * self.radius**2


@dataclass(frozen=True)
class PayloadParams:
    """The hanging payload and its tether (the 'payload tether')."""

    mass: float = quantity(1.0, "kg", "payload mass m_P (paper)", POSITIVE)
    tether_length: float = quantity(1.0, "m", "unstretched payload tether length l_P (chosen)", POSITIVE)
    diameter: float = quantity(0.15, "m", "drag reference diameter of the payload (chosen)", POSITIVE)
    drag_coefficient: float = quantity(1.05, "1", "bluff body (cube face-on)", NON_NEGATIVE)
    tether_stiffness: float = quantity(2.0e4, "N/m", "axial stiffness EA / l_P of the payload tether", POSITIVE)
    tether_damping: float = quantity(20.0, "N.s/m", "axial damping of the payload tether", NON_NEGATIVE)
    ground_stiffness: float = quantity(2.0e4, "N/m", "penalty stiffness of the ground contact", POSITIVE)
    ground_damping: float = quantity(200.0, "N.s/m", "damping of the ground contact", NON_NEGATIVE)
    ground_friction: float = quantity(0.5, "1", "Coulomb friction coefficient payload/ground", NON_NEGATIVE)
    friction_slip_speed: float = quantity(0.02, "m/s", "regularisation speed of Coulomb friction", POSITIVE)

    def __post_init__(self) -> None:
        raise_if_problems(bound_problems(self))

    @property
    def frontal_area(self) -> float:
        """Drag reference area pi d^2 / 4 [m^2]."""
        return math.pi * self.diameter**2 / 4.0


@dataclass(frozen=True)
class TetherParams:
    """The n robot tethers from the balloon surface to the UGV centres."""

    count: int = quantity(3, "1", "number of UGVs and tethers n (paper)")
    length: float = quantity(4.0, "m", "unstretched tether length l_R (chosen)", POSITIVE)
    model: TetherModel = quantity("elastic", "", "'rigid' (paper, bilateral constraint) or 'elastic' (unilateral)")
    stiffness: float = quantity(5.0e3, "N/m", "axial stiffness EA / l_R of each tether (elastic model)", POSITIVE)
    damping: float = quantity(20.0, "N.s/m", "axial damping of each tether (elastic model)", NON_NEGATIVE)
    attach_elevation: float = quantity(math.radians(30.0), "rad", "attachment latitude above the equator (paper)",
                                       Bounds(-math.pi / 2, math.pi / 2, low_open=True, high_open=True))
    azimuth_offset: float = quantity(0.0, "rad", "body-frame azimuth of tether 1; tether i at +2 pi (i-1)/n")
    baumgarte_rate: float = quantity(20.0, "1/s", "drift-stabilisation rate of the rigid constraint", POSITIVE)

    def __post_init__(self) -> None:
        problems = []
        if not isinstance(self.count, int) or isinstance(self.count, bool) or self.count < 1:
            problems.append(f"TetherParams.count = {self.count!r}: must be an integer >= 1")
        problems += bound_problems(self)
        if self.model not in TETHER_MODELS:
            problems.append(f"TetherParams.model = {self.model!r}: allowed: {', '.join(TETHER_MODELS)}")
        if not math.isfinite(float(self.azimuth_offset)):
            problems.append(f"TetherParams.azimuth_offset = {self.azimuth_offset!r}: must be finite")
        raise_if_problems(problems)


#: The number of robots (UGVs and tethers) the FMUs are built for by default: TetherParams.count's default, stated once.
N_UGV: int = TetherParams().count
#: The robot counts the FMUs can be built for (``cosim build --robots N``): three is the fewest that hold the
#: balloon taut in every direction (the paper's); twelve, the most the tests and benches cover.
ROBOT_COUNTS: tuple[int, ...] = tuple(range(3, 13))


def check_robot_count(robots: object) -> int:
    """``robots`` as an int if it is one of ROBOT_COUNTS; ParameterError naming it otherwise."""
    if isinstance(robots, bool) or not isinstance(robots, int) or robots not in ROBOT_COUNTS:
        raise ParameterError([f"robots = {robots!r}: allowed: {', '.join(map(str, ROBOT_COUNTS))}"])
    return robots


@dataclass(frozen=True)
class UgvParams:
    """One mecanum-wheel UGV (configuration kinematic model)."""

    a_max: float = quantity(0.1, "m/s2", "limit of |ax| and |ay| each (paper)", POSITIVE)
    alpha_max: float = quantity(0.5, "rad/s2", "limit of |d omega/dt| (chosen)", POSITIVE)
    wheel_radius: float = quantity(0.05, "m", "mecanum wheel radius r (chosen)", POSITIVE)
    lx: float = quantity(0.15, "m", "half wheelbase, centre to axle (chosen)", POSITIVE)
    ly: float = quantity(0.15, "m", "half track, centre to wheel plane (chosen)", POSITIVE)

    def __post_init__(self) -> None:
        raise_if_problems(bound_problems(self))


@dataclass(frozen=True)
class PhysicalLimits:
    """Bounds beyond which a plant state is taken as non-physical: the run stops there, naming the quantity."""

    max_tension: float = quantity(200.0, "N", "largest robot tether tension a run accepts (nominal: ~10 N)", POSITIVE)
    max_stretch: float = quantity(0.05, "m", "largest tether stretch beyond its length a run accepts", POSITIVE)
    robot_radius: float = quantity(0.25, "m", "radius of the sphere a robot occupies around its centre", POSITIVE)

    def __post_init__(self) -> None:
        raise_if_problems(bound_problems(self))


@dataclass(frozen=True)
class PlantParams:
    """Everything the balloon-payload-tether plant needs."""

    environment: Environment = EARTH_LAB
    balloon: BalloonParams = field(default_factory=BalloonParams)
    payload: PayloadParams = field(default_factory=PayloadParams)
    tethers: TetherParams = field(default_factory=TetherParams)
    limits: PhysicalLimits = field(default_factory=PhysicalLimits)

    def __post_init__(self) -> None:
        lift = net_buoyancy(self.balloon, self.environment)
        if lift <= 0.0:
            raise ParameterError(
                [
                    f"BalloonParams.mass = {self.balloon.mass!r} kg: the balloon cannot lift its own structure "
                    f"in '{self.environment.name}' (net buoyancy {lift:.3g} N must be > 0); "
                    f"at diameter {self.balloon.diameter!r} m the mass must be < "
                    f"{(self.environment.rho_air - self.environment.rho_gas) * self.balloon.volume:.4g} kg"
                ]
            )


MYLAR_12UM_AREAL_DENSITY = 1390.0 * 12e-6  # [kg/m^2]: 12 um biaxially oriented PET film (Mylar), 1390 kg/m^3


def mars_balloon(diameter: float = 10.0) -> BalloonParams:
    """An envelope that floats the 1 kg payload on Mars: 12 um Mylar, mass = areal density x pi d^2.

    At d = 10 m: 5.24 kg structure, net buoyancy 16.6 N, 12.9 N left for the tethers after
    the 1 kg payload's 3.7 N (python -m cosim.lift gives the smallest such envelope, 7.3 m).
    The larger sphere turns against more air: rotational damping 0.5 N m s/rad (chosen).
    """
    return BalloonParams(mass=MYLAR_12UM_AREAL_DENSITY * math.pi * diameter**2, diameter=diameter, rotational_damping=0.5)


def mars_plant() -> PlantParams:
    """The Mars preset: the Mars atmosphere, a 10 m Mylar balloon, 12 m robot tethers, a 2 m payload tether."""
    return PlantParams(environment=MARS, balloon=mars_balloon(), payload=PayloadParams(tether_length=2.0),
                       tethers=TetherParams(length=12.0))


def net_buoyancy(balloon: BalloonParams, env: Environment) -> float:
    """Net upward force on the empty balloon, paper eq. (1) [N].

    F_Bz = (rho_a - rho_g) V_B g - m_B g.
    """
    return (env.rho_air - env.rho_gas) * balloon.volume * env.g - balloon.mass * env.g


def build_parameters(builders: list[tuple[str, str, Any]]) -> list[Any]:
    """Construct several parameter dataclasses, reporting every problem of all of them at once.

    ``builders`` holds (class-name prefix in messages, FMU variable prefix, zero-argument constructor).
    Messages name the FMU variable, e.g. 'BalloonParams.mass' becomes 'balloon.mass'.
    """
    problems, built = [], []
    for class_prefix, fmu_prefix, make in builders:
        try:
            built.append(make())
        except ParameterError as error:
            renamed = f"{fmu_prefix}." if fmu_prefix else ""
            renamed_problems = [p.replace(f"{class_prefix}.", renamed) for p in error.problems]
            problems += [p for p in renamed_problems if p not in problems]  # one line per problem
            built.append(None)
    if problems:
        raise ParameterError(problems)
    return built
