"""The real actuator: a proportional 3/3 valve by ISO 6358 between a supply, the air
spring and the atmosphere (``[actuator] model = "valve"``), the plant a vehicle
engineer would build:

* the chamber on its **absolute** pressure ``p_abs = static_pressure + p_as`` (Pa), the
  polytropic law ``dp_abs/dt = n/V (R T m_dot - p_abs dV/dt)``, ``V = A_as (z_as0 + z_s -
  z_u)`` (eqs. 6, 8 on the absolute pressure), so the air spring's own stiffness
  ``n p_abs A_as^2 / V`` comes out of the physics;
* a proportional 3/3 valve: a spool ``s`` in [-1, 1] (first-order lag of time constant
  ``spool_time_constant`` towards ``u / full_scale_voltage``, clipped to [-1, 1], a slew
  rate, an overlap dead band); for ``s > 0`` the supply port (``supply_pressure``,
  conductance ``sonic_conductance``) is open to the chamber, for ``s < 0`` the exhaust port
  (``atmospheric_pressure``, ``exhaust_conductance``);
* orifice flow by ISO 6358 (:func:`orifice_flow`), choked below the critical pressure
  ratio ``b``, subsonic above it, linear (laminar) above ``laminar_pressure_ratio`` so the
  law has a finite slope through zero pressure difference; the law itself reverses the
  flow when the chamber is above the supply or below the atmosphere;
* the plant faults (:mod:`..faults`): the spool stuck, the supply lost, a leak.

Its one state per corner is the spool position (``spool``, -1..1, closed at t = 0); it
records ``spool``, ``p_abs`` (Pa abs) and ``mass_flow`` (kg/s into the chamber).
:meth:`ValveActuator.compiled` packs the plain :class:`ValveParams` tuple the compiled
laws read (with the plant faults' times).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar, Literal, NamedTuple

from pydantic import Field, model_validator

from .._compiling import inlined
from ..status import OK, PRESSURE
from . import compiled
from .interface import ActuatorConfig, Column, CornerGas

#: ISO 6358 / ISO 8778 reference conditions (the "ANR" standard atmosphere): density
#: rho0 (kg/m^3) at T0 (K), 100 kPa, 65% relative humidity.
REFERENCE_DENSITY = 1.185
REFERENCE_TEMPERATURE = 293.15


class ValveParams(NamedTuple):
    """The compiled valve (plain floats, SI). Fault times are ``inf`` when the fault
    does not happen."""

    static_pressure: float  # Pa abs
    supply_pressure: float  # Pa abs
    atmospheric_pressure: float  # Pa abs
    supply_conductance: float  # m^3/(s Pa)
    exhaust_conductance: float  # m^3/(s Pa)
    critical_pressure_ratio: float  # b (-)
    laminar_pressure_ratio: float  # r_lam (-)
    laminar_slope: float  # phi(r_lam) / (1 - r_lam) (-)
    flow_scale: float  # rho0 sqrt(T0/T) (kg/m^3)
    full_scale_voltage: float  # V
    spool_time_constant: float  # s
    spool_slew_rate: float  # 1/s
    dead_band: float  # fraction of the spool stroke
    stuck_time: float  # s (valve_stuck fault)
    supply_loss_time: float  # s (supply_lost fault)
    supply_decay_time: float  # s
    leak_time: float  # s (leak fault)
    leak_conductance: float  # m^3/(s Pa)


def _phi_subsonic(r: float, b: float) -> float:
    """ISO 6358 subsonic branch ``sqrt(1 - ((r - b)/(1 - b))^2)`` (Python floats)."""
    return math.sqrt(1.0 - ((r - b) / (1.0 - b)) ** 2)


def fault_times(faults: Sequence[Any]) -> dict[str, float]:
    """The keyword arguments of :meth:`ValveActuator.compiled_with` the plant faults set."""
    out: dict[str, float] = {}
    for f in faults:
        if f.type == "valve_stuck":
            out["stuck_time"] = float(f.time)
        elif f.type == "supply_lost":
            out["supply_loss_time"] = float(f.time)
            out["supply_decay_time"] = float(f.decay_time)
        elif f.type == "leak":
            out["leak_time"] = float(f.time)
            out["leak_conductance"] = float(f.conductance)
    return out


class ValveActuator(ActuatorConfig):
    """A real proportional valve (module docstring); the conductances default to the
    sizing :meth:`conductances` documents."""

    model: Literal["valve"] = Field(
        "valve", description="'ideal': the paper's eqs. 7-8; 'valve': ISO 6358 valve, p_abs"
    )

    state_names: ClassVar[tuple[str, ...]] = ("spool",)
    record_columns: ClassVar[tuple[Column, ...]] = (
        Column("spool", "-", "valve spool position (-1 exhaust .. 1 supply)"),
        Column("p_abs", "Pa", "absolute chamber pressure"),
        Column("mass_flow", "kg/s", "mass flow into the chamber"),
    )
    plant_faults: ClassVar[tuple[str, ...]] = ("valve_stuck", "supply_lost", "leak")

    static_pressure: float = Field(
        4.0e5, gt=0.0, le=1.0e8, description="static charge of the chamber (Pa abs)"
    )
    supply_pressure: float = Field(8.0e5, gt=0.0, le=1.0e8, description="supply (Pa abs)")
    atmospheric_pressure: float = Field(
        1.01325e5, gt=0.0, le=1.0e7, description="atmosphere (Pa abs)"
    )
    sonic_conductance: float | None = Field(
        None,
        gt=0.0,
        le=1.0e-3,
        description="ISO 6358 C of the supply port (m^3/(s Pa)); none: sized from valve_gain",
    )
    exhaust_conductance: float | None = Field(
        None,
        gt=0.0,
        le=1.0e-3,
        description="ISO 6358 C of the exhaust port (m^3/(s Pa)); none: sized from valve_gain",
    )
    critical_pressure_ratio: float = Field(
        0.3, ge=0.0, lt=0.99, description="ISO 6358 critical pressure ratio b (-)"
    )
    laminar_pressure_ratio: float = Field(
        0.999, gt=0.0, lt=1.0, description="pressure ratio above which the flow is linear (-)"
    )
    full_scale_voltage: float = Field(
        10.0, gt=0.0, le=1000.0, description="voltage that opens the spool fully (V)"
    )
    spool_time_constant: float = Field(
        0.005, gt=0.0, le=1.0, description="first-order spool lag (s)"
    )
    spool_slew_rate: float | None = Field(
        200.0, gt=0.0, le=1.0e6, description="spool slew-rate limit (stroke fractions/s); none"
    )
    dead_band: float = Field(
        0.0, ge=0.0, lt=1.0, description="spool overlap: no flow while |s| <= dead_band (-)"
    )

    @model_validator(mode="after")
    def _check(self) -> ValveActuator:
        if self.static_pressure <= self.atmospheric_pressure:
            raise ValueError(
                f"actuator.static_pressure = {self.static_pressure:.6g} Pa must be above "
                f"actuator.atmospheric_pressure = {self.atmospheric_pressure:.6g} Pa (the "
                "static charge is an absolute pressure above the atmosphere)"
            )
        if self.supply_pressure <= self.static_pressure:
            raise ValueError(
                f"actuator.supply_pressure = {self.supply_pressure:.6g} Pa must be above "
                f"actuator.static_pressure = {self.static_pressure:.6g} Pa (the supply must "
                "be able to fill the chamber at its static charge)"
            )
        if self.laminar_pressure_ratio <= self.critical_pressure_ratio:
            raise ValueError(
                f"actuator.laminar_pressure_ratio = {self.laminar_pressure_ratio} must be "
                f"above actuator.critical_pressure_ratio = {self.critical_pressure_ratio} "
                "(valid: b < r_lam < 1)"
            )
        return self

    def phi(self, r: float) -> float:
        """The ISO 6358 flow function phi(r) (Python twin of the compiled :func:`phi`:
        tests hold them equal)."""
        b, r_lam = self.critical_pressure_ratio, self.laminar_pressure_ratio
        return float(phi(r, b, r_lam, _phi_subsonic(r_lam, b) / (1.0 - r_lam)))

    def conductances(self, valve_gain: float, gas_temperature: float) -> tuple[float, float]:
        """``(supply C, exhaust C)`` (m^3/(s Pa)): the given ones, or sized so that the
        full-open flow at the static charge ``p0`` equals the ideal model's
        ``valve_gain * full_scale_voltage`` both ways (the small-signal valve is then the
        ideal one with the same ``valve_gain``):

            C_supply  = valve_gain U_fs / (rho0 sqrt(T0/T) p_supply phi(p0 / p_supply))
            C_exhaust = valve_gain U_fs / (rho0 sqrt(T0/T) p0 phi(p_atm / p0))
        """
        q = valve_gain * self.full_scale_voltage
        scale = REFERENCE_DENSITY * math.sqrt(REFERENCE_TEMPERATURE / gas_temperature)
        c_in = self.sonic_conductance
        if c_in is None:
            r = self.static_pressure / self.supply_pressure
            c_in = q / (scale * self.supply_pressure * self.phi(r))
        c_out = self.exhaust_conductance
        if c_out is None:
            r = self.atmospheric_pressure / self.static_pressure
            c_out = q / (scale * self.static_pressure * self.phi(r))
        return c_in, c_out

    def equivalent_valve_gain(
        self, valve_gain: float, gas_temperature: float
    ) -> tuple[float, float]:
        """The ideal model's ``valve_gain`` (kg/(s V)) the valve linearises to at the static
        charge, filling and venting: ``C rho0 sqrt(T0/T) p_up phi(p_down/p_up) / U_fs``
        (no dead band). With the default (sized) conductances both equal ``valve_gain``."""
        c_in, c_out = self.conductances(valve_gain, gas_temperature)
        scale = REFERENCE_DENSITY * math.sqrt(REFERENCE_TEMPERATURE / gas_temperature)
        u = self.full_scale_voltage
        p0, p_s, p_atm = self.static_pressure, self.supply_pressure, self.atmospheric_pressure
        return (
            c_in * scale * p_s * self.phi(p0 / p_s) / u,
            c_out * scale * p0 * self.phi(p_atm / p0) / u,
        )

    def compiled_with(
        self,
        valve_gain: float,
        gas_temperature: float,
        *,
        stuck_time: float = math.inf,
        supply_loss_time: float = math.inf,
        supply_decay_time: float = 1.0,
        leak_time: float = math.inf,
        leak_conductance: float = 0.0,
    ) -> ValveParams:
        """The plain-float tuple the compiled laws read (``valve_gain`` kg/(s V) and the
        gas temperature T (K) of the air spring size the conductances)."""
        b, r_lam = self.critical_pressure_ratio, self.laminar_pressure_ratio
        c_in, c_out = self.conductances(valve_gain, gas_temperature)
        slew = math.inf if self.spool_slew_rate is None else float(self.spool_slew_rate)
        return ValveParams(
            static_pressure=float(self.static_pressure),
            supply_pressure=float(self.supply_pressure),
            atmospheric_pressure=float(self.atmospheric_pressure),
            supply_conductance=float(c_in),
            exhaust_conductance=float(c_out),
            critical_pressure_ratio=float(b),
            laminar_pressure_ratio=float(r_lam),
            laminar_slope=_phi_subsonic(r_lam, b) / (1.0 - r_lam),
            flow_scale=REFERENCE_DENSITY * math.sqrt(REFERENCE_TEMPERATURE / gas_temperature),
            full_scale_voltage=float(self.full_scale_voltage),
            spool_time_constant=float(self.spool_time_constant),
            spool_slew_rate=slew,
            dead_band=float(self.dead_band),
            stuck_time=float(stuck_time),
            supply_loss_time=float(supply_loss_time),
            supply_decay_time=float(supply_decay_time),
            leak_time=float(leak_time),
            leak_conductance=float(leak_conductance),
        )

    def compiled(self, gas: CornerGas, faults: Sequence[Any] = ()) -> ValveParams:
        table = self
        if gas.static_pressure is not None:  # the corner's own charge
            table = self.model_copy(update={"static_pressure": float(gas.static_pressure)})
        return table.compiled_with(gas.valve_gain, gas.gas_temperature, **fault_times(faults))

    def static_pressure_offset(self, charge: float | None = None) -> float:
        return float(self.static_pressure if charge is None else charge)

    def check_charge(self, charge: float, where: str) -> None:
        if not self.atmospheric_pressure < charge < self.supply_pressure:
            raise ValueError(
                f"{where}: its static charge {charge:.6g} Pa abs must be between "
                f"actuator.atmospheric_pressure = {self.atmospheric_pressure:.6g} Pa and "
                f"actuator.supply_pressure = {self.supply_pressure:.6g} Pa (raise the supply, "
                "the air spring's area or lower vehicle.air_load_share)"
            )

    def spool_overlap(self) -> tuple[float, float]:
        return float(self.dead_band), float(self.full_scale_voltage)

    def initial_state(self) -> tuple[float, ...]:
        return (0.0,)  # the spool at rest, closed

    def check_initial(self, p_as: float, where: str) -> None:
        if self.static_pressure + p_as <= 0.0:
            raise ValueError(
                f"{where} = {p_as:.6g} Pa: the absolute chamber pressure "
                f"actuator.static_pressure + p_as = {self.static_pressure + p_as:.6g} Pa must "
                f"be > 0 (valid: p_as > {-self.static_pressure:.6g} Pa)"
            )


# ------------------------------------------------------------------ compiled laws
# @inlined (LLVM-level inlining): numba's inline="always" copied the valve's branch into
# the four rhs calls of every RK4 stepping loop and multiplied the cold compile time.


@inlined
def phi(r: float, b: float, r_lam: float, laminar_slope: float) -> float:
    """ISO 6358 flow function of the pressure ratio ``r = p_down/p_up`` in [0, 1]:
    1 (choked, ``r <= b``), ``sqrt(1 - ((r - b)/(1 - b))^2)`` (subsonic) and, above
    ``r_lam``, the line ``laminar_slope (1 - r)`` matched to it in value at ``r_lam``
    (zero at ``r = 1`` with a finite slope)."""
    if r <= b:
        return 1.0
    if r < r_lam:
        q = (r - b) / (1.0 - b)
        return math.sqrt(1.0 - q * q)
    return laminar_slope * (1.0 - r)


@inlined
def orifice_flow(c: float, p1: float, p2: float, v: ValveParams) -> float:
    """Mass flow (kg/s) through an orifice of sonic conductance ``c`` (m^3/(s Pa)) from
    port 1 (``p1``, Pa abs) to port 2 (``p2``): ISO 6358 ``C rho0 sqrt(T0/T) p_up
    phi(p_down/p_up)``, negative when ``p2 > p1`` (the flow reverses, the law is odd in
    the pressure difference)."""
    b, r_lam, slope = v.critical_pressure_ratio, v.laminar_pressure_ratio, v.laminar_slope
    if p1 >= p2:
        return c * v.flow_scale * p1 * phi(p2 / p1, b, r_lam, slope)
    return -c * v.flow_scale * p2 * phi(p1 / p2, b, r_lam, slope)


@inlined
def port_opening(s: float, dead_band: float) -> float:
    """The opening (-1..1) of spool position ``s``: zero inside the overlap
    ``|s| <= dead_band``, then linear to 1 at the full stroke."""
    if s > dead_band:
        return (s - dead_band) / (1.0 - dead_band)
    if s < -dead_band:
        return (s + dead_band) / (1.0 - dead_band)
    return 0.0


@inlined
def chamber_mass_flow(
    p_abs: float, s: float, v: ValveParams, p_supply: float, leak: float
) -> float:
    """Mass flow into the chamber (kg/s) at chamber pressure ``p_abs`` (Pa abs), spool
    ``s``, supply pressure ``p_supply`` (Pa abs) and leak conductance ``leak``
    (m^3/(s Pa), to the atmosphere): supply port for an opening > 0, exhaust port for
    < 0, the leak always."""
    a = port_opening(s, v.dead_band)
    m_dot = 0.0
    if a > 0.0:
        m_dot = a * orifice_flow(v.supply_conductance, p_supply, p_abs, v)
    elif a < 0.0:
        m_dot = -a * orifice_flow(v.exhaust_conductance, v.atmospheric_pressure, p_abs, v)
    if leak > 0.0:
        m_dot += orifice_flow(leak, v.atmospheric_pressure, p_abs, v)
    return m_dot


@inlined
def spool_rate(s: float, u: float, v: ValveParams, free: float) -> float:
    """ds/dt (1/s): the first-order lag towards ``clip(u / U_fs, -1, 1)``, limited to the
    slew rate; zero once the valve is stuck (``free == 0``)."""
    if free == 0.0:
        return 0.0
    cmd = min(max(u / v.full_scale_voltage, -1.0), 1.0)
    rate = (cmd - s) / v.spool_time_constant
    return min(max(rate, -v.spool_slew_rate), v.spool_slew_rate)


@inlined
def valve_exogenous(t: float, v: ValveParams) -> tuple[float, float, float]:
    """The valve's time-dependent inputs at t (s), from the plant faults:
    ``(supply pressure (Pa abs), leak conductance (m^3/(s Pa)), spool free (1/0))``.
    The supply decays exponentially to the atmosphere from ``supply_loss_time``."""
    p_supply = v.supply_pressure
    if t >= v.supply_loss_time:
        decay = math.exp(-(t - v.supply_loss_time) / v.supply_decay_time)
        p_supply = v.atmospheric_pressure + (v.supply_pressure - v.atmospheric_pressure) * decay
    leak = v.leak_conductance if t >= v.leak_time else 0.0
    free = 0.0 if t >= v.stuck_time else 1.0
    return p_supply, leak, free


# ------------------------------------------------------------------ the interface (compiled.py)


@inlined
def _exogenous(act: ValveParams, t: float) -> tuple[float, float, float]:
    return valve_exogenous(t, act)


@inlined
def _compression_pressure(act: ValveParams, p_as: float) -> float:
    return act.static_pressure + p_as


@inlined
def _inflow(act, p_chamber, x, j, u, aexo, gas_constant, gas_temperature, area):
    # eq. (8) on the absolute pressure: the ISO 6358 valve's mass flow
    m_dot = chamber_mass_flow(p_chamber, x[j], act, aexo[0], aexo[1])
    return gas_constant * gas_temperature * m_dot / area


@inlined
def _rates(act, x, j, u, aexo, dx):
    dx[j] = spool_rate(x[j], u, act, aexo[2])


@inlined
def _check(act: ValveParams, p_as: float) -> int:
    return PRESSURE if act.static_pressure + p_as <= 0.0 else OK


@inlined
def _record(act, p_as, x, j, aexo, vals, i):
    p_abs = act.static_pressure + p_as
    vals[i] = x[j]
    vals[i + 1] = p_abs
    vals[i + 2] = chamber_mass_flow(p_abs, x[j], act, aexo[0], aexo[1])
    return i + 3


compiled.actuator_exogenous.implement(ValveParams, _exogenous)
compiled.compression_pressure.implement(ValveParams, _compression_pressure)
compiled.chamber_inflow.implement(ValveParams, _inflow)
compiled.actuator_rates.implement(ValveParams, _rates)
compiled.actuator_check.implement(ValveParams, _check)
compiled.actuator_record.implement(ValveParams, _record)
