"""The record of a z-fold deployment: :class:`Recorder` keeps the histories at every
communication point while the master runs; :class:`Deployment` is the result: the
histories, the base reaction, the energy book, the crossings, the collapse bound, the
summary (``docs/theory.md §13``).

The energy book (:meth:`Deployment.energy`) computes every piece from the records, by
its own integral, independently of the stepper's update:

* the kinetic energy T from the recorded angles and rates;
* gravity's potential U_g from the angles;
* the dampers' work ``int c |dpsi|^2 dt`` and, with a gas, the pressure's work on the
  structure ``int p_gauge dV`` and the ramp's ``int sum_j -dpsi_j (M_j + (p_j/2)
  dV_j/dphi) dt`` (the regularization: zero above phi_reg), by the trapezoidal rule
  over the records, with the values on each side of an event (the law's jumps, the
  impacts' rate reversals);
* at constant pressure the pressure's and the law's work in closed form (state
  functions: ``p sum_j (V_j(phi_j) - V_j(phi0_j))``, minus the folds' potential);
* the impacts' losses from T just before and just after each impact.

The balance ``T + D + L + dU_g = W_p + W_ramp`` closes to the integrator's error,
second order in the step.  With a gas, its own book: the supply's enthalpy ``int mdot
c_p T_s dt`` against the change of the gas's internal energy ``c_v (m T - m0 T0)`` plus
``int p_abs dV`` (the heat exchanged: 0 adiabatic; isothermal, what keeps T fixed).
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from .joints import fold_laws
from .loads import FoldVolumes, fold_potential, kink_law, straight_volume
from .mechanics import Chain
from .scene import ZFold

__all__ = ["Recorder", "Results", "Deployment", "GAS_COLUMNS", "fold_columns", "gas_columns", "write_columns"]

#: The gas's recorded quantities: name -> unit.
GAS_COLUMNS = {"p_abs": "Pa", "mass": "kg", "temperature": "K", "volume": "m^3", "internal_energy": "J",
               "mdot": "kg/s", "supplied_mass": "kg", "supplied_enthalpy": "J", "work": "J"}


class Recorder:
    """The histories at every communication point, in lists (arrays at the end): ``t``,
    the folds' psi, dpsi, ddpsi, law moments M (the approach side at an event) and
    pressures p; the gas's state; at an event the two sides (angles, rates before an
    impact, moments of the depart side)."""

    def __init__(self, stepper, gas: bool) -> None:
        self._constant = not stepper.pressure.needs_volumes and not gas
        self._p0 = list(stepper.p)
        self.t: list = []
        self.psi: list = []
        self.v: list = []
        self.a: list = []
        self.M: list = []
        self.p: list = []
        self.gas: Optional[list] = [] if gas else None  # the gas's states
        self._source = stepper.pressure
        self.events: dict = {}
        self.add(stepper)

    def add(self, s) -> None:
        """The stepper's current point (after a step, or the start)."""
        if s.hits:
            self.events[len(self.t)] = (list(s.approach), list(s.depart), s.v_before, list(s.M_next))
        self.t.append(s.t)
        self.psi.extend(s.psi)
        self.v.extend(s.v)
        self.a.extend(s.a)
        self.M.extend(s.M)
        if not self._constant:
            self.p.extend(s.p)
        if self.gas is not None:
            self.gas.append(s.pressure.state)

    def arrays(self) -> dict:
        k = len(self.t)
        out = {"t": np.array(self.t)}
        for name in ("psi", "v", "a", "M", "p"):
            if name == "p" and self._constant:
                out[name] = np.tile(np.array(self._p0, dtype=float), (k, 1))
                continue
            out[name] = np.array(getattr(self, name), dtype=float).reshape(k, -1)
        if self.gas is None:
            out["gas"] = None
        else:
            rows = [self._source.row(st) for st in self.gas]
            out["gas"] = {n: np.array([r[n] for r in rows], dtype=float) for n in GAS_COLUMNS}
        return out


def fold_columns(t: np.ndarray, phi: np.ndarray, dpsi: np.ndarray, moments: np.ndarray,
                 pressure: np.ndarray) -> list[tuple[str, str, np.ndarray]]:
    """The histories every engine writes first, as (name, unit, values): t [s], then each
    fold's phi [rad], dphi/dt [rad/s] (from dpsi, the hinge rate), M [N m] and p [Pa]
    (arrays of one row per record, one column per fold)."""
    cols = [("t", "s", t)]
    for j in range(phi.shape[1]):
        cols += [(f"phi_{j + 1}", "rad", phi[:, j]), (f"dphi_{j + 1}", "rad/s", 0.5 * dpsi[:, j]),
                 (f"M_{j + 1}", "N m", moments[:, j]), (f"p_{j + 1}", "Pa", pressure[:, j])]
    return cols


def gas_columns(gas: Optional[dict]) -> list[tuple[str, str, np.ndarray]]:
    """The gas's histories (``gas``: name -> values per record, the keys of
    :data:`GAS_COLUMNS`) as gas_<name> columns; none without gas."""
    return [] if gas is None else [(f"gas_{k}", GAS_COLUMNS[k], v) for k, v in gas.items()]


def _trapezoid(t: np.ndarray, left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Cumulative trapezoid: int over [t_k, t_k+1] from ``right[k]`` (the value as the
    interval starts) and ``left[k+1]`` (as it ends); 0 at the first record."""
    inc = 0.5 * np.diff(t) * (right[:-1] + left[1:])
    return np.concatenate([[0.0], np.cumsum(inc)])


class Results:
    """What both engines' results share, from their attributes ``zfold``, ``t``,
    ``psi``, ``pressure`` (each fold's gauge pressure [Pa] per record), ``gas`` (None,
    or arrays of :data:`GAS_COLUMNS`), ``deploy_time``, ``settle_time``, ``zero_times``
    and the counts; each engine adds its histories, books and loads."""

    @property
    def phi(self) -> np.ndarray:
        return 0.5 * self.psi

    @property
    def final_phi(self) -> np.ndarray:
        return 0.5 * self.psi[-1]

    @property
    def settled(self) -> bool:
        """Whether the run reached the settled state (damped runs only)."""
        return bool(np.isfinite(self.settle_time))

    def record_at(self, time: Optional[float] = None) -> int:
        """The index of the record nearest ``time`` [s] (default the deployment), from
        the first at or after it."""
        return min(int(np.searchsorted(self.t, self.deploy_time if time is None else time)), self.t.size - 1)

    def wrinkling_moment(self) -> np.ndarray:
        """M_w(p(t)) [N m] at the clamp (the first segment's pressure: fold 1's)."""
        p = self.pressure[:, 0]
        return np.where(p > 0.0, p, 0.0) * (0.5 * math.pi * self.zfold.radius ** 3)

    def write_histories(self, path: str | Path, fmt: str = "parquet") -> Path:
        """Write the engine's ``histories()`` to ``path`` (:func:`write_columns`)."""
        return write_columns(self.histories(), path, fmt)

    def summary_core(self, energy: dict, book: dict, fmu_calls: Optional[int]) -> dict:
        """The summary's keys both engines give (JSON values; None for what does not
        apply): ``energy`` the engine's ``energy()``, ``book`` what of it the summary
        shows, ``fmu_calls`` the law's FMU calls (None: not counted)."""
        return {
            "deploy_time": float(self.deploy_time) if math.isfinite(self.deploy_time) else None,
            "settle_time": float(self.settle_time) if self.settled else None,
            "fold_times": [float(x) if math.isfinite(x) else None for x in self.zero_times],
            "energy_error": energy["rel_error"],
            "max_energy_error": energy["max_rel_error"],
            "energy": book,
            "base_peaks": self.base_peaks(),
            "collapse": self.collapse(),
            "first_crossing": self.crossing(),
            "tip_speed": self.tip_speed(),
            "final_phi": [float(x) for x in self.final_phi],
            "until": self.until,
            "steps": int(self.steps),
            "event_steps": int(self.event_steps),
            "impacts": int(self.impacts),
            "fmu_calls": fmu_calls,
            "wall_s": float(self.wall_s),
            "law": self.law_name,
            "step": float(self.step),
        }

    def gas_summary(self) -> dict:
        """The gas's masses [kg], gauge pressures [Pa] and volumes [m^3] at the start,
        peak and end (the run must have a gas)."""
        g = self.gas
        p = g["p_abs"] - self.zfold.ambient_pressure
        return {"mass_start": float(g["mass"][0]), "mass_supplied": float(g["supplied_mass"][-1]),
                "mass_end": float(g["mass"][-1]), "pressure_start": float(p[0]), "pressure_peak": float(np.max(p)),
                "pressure_end": float(p[-1]), "volume_start": float(g["volume"][0]),
                "volume_end": float(g["volume"][-1]), "straight_volume": straight_volume(self.zfold)}


class Deployment(Results):
    """The result of a deployment (:func:`tubefold.deploy.engines.planar.deploy`).

    Histories at every communication point (rows): ``t`` [s], ``psi``, ``dpsi``,
    ``ddpsi`` (the folds' relative rotation 2 phi [rad], its rate and acceleration),
    ``moments`` (M of each fold [N m], the approach side at events), ``pressure`` (each
    fold's gauge pressure [Pa]), ``gas`` (None without a gas model; else arrays of
    :data:`GAS_COLUMNS`), ``base`` (the clamp's force F_x, F_y [N] and moment [N m]
    about the root, on the tube), ``kinetic`` [J], ``dissipated`` (lost in the stops'
    impacts so far [J]), ``damping_work`` (the dampers' [J]).  Scalars: ``deploy_time``,
    ``settle_time`` (nan: not settled), ``zero_times`` (each fold's first phi = 0),
    ``until``, ``steps``, ``event_steps``, ``impacts``, ``fmu_calls``, ``wall_s``.
    """

    def __init__(self, *, zfold: ZFold, law_name: str, step: float, events: bool, record: dict, event_rows: dict,
                 deploy_time: float, settle_time: float, settle_tol: float, until: str, zero_times: Sequence[float],
                 steps: int, event_steps: int, impacts: int, fmu_calls: int, wall_s: float) -> None:
        self.zfold, self.law_name, self.step, self.events = zfold, law_name, step, events
        self.t, self.psi, self.dpsi, self.ddpsi = record["t"], record["psi"], record["v"], record["a"]
        self.moments, self.pressure, self.gas = record["M"], record["p"], record["gas"]
        self.event_rows = event_rows
        self.deploy_time, self.settle_time, self.settle_tol, self.until = deploy_time, settle_time, settle_tol, until
        self.zero_times = np.asarray(zero_times, dtype=float)
        self.steps, self.event_steps, self.impacts = steps, event_steps, impacts
        self.fmu_calls, self.wall_s = fmu_calls, wall_s
        self.chain = Chain.of(zfold)
        self._cache: dict = {}

    # ---------------------------------------------------------------- histories
    def head(self, n: int) -> "Deployment":
        """The first n records of the run (to compare it with one that stopped earlier)."""
        rec = {"t": self.t[:n], "psi": self.psi[:n], "v": self.dpsi[:n], "a": self.ddpsi[:n],
               "M": self.moments[:n], "p": self.pressure[:n],
               "gas": None if self.gas is None else {k: v[:n] for k, v in self.gas.items()}}
        return Deployment(zfold=self.zfold, law_name=self.law_name, step=self.step, events=self.events, record=rec,
                          event_rows={k: v for k, v in self.event_rows.items() if k < n},
                          deploy_time=self.deploy_time, settle_time=self.settle_time, settle_tol=self.settle_tol,
                          until=self.until, zero_times=self.zero_times, steps=self.steps,
                          event_steps=self.event_steps, impacts=self.impacts, fmu_calls=self.fmu_calls,
                          wall_s=self.wall_s)

    def _sides(self) -> dict:
        """Each record's two sides: the values as the interval before it ends (``*_l``)
        and as the one after it starts (``*_r``): angles, rates, law moments."""
        if "sides" not in self._cache:
            phi_l, phi_r = self.phi.copy(), self.phi.copy()
            v_l, M_r = self.dpsi.copy(), self.moments.copy()
            for k, (approach, depart, v_before, m_next) in self.event_rows.items():
                phi_l[k], phi_r[k], M_r[k] = approach, depart, m_next
                if v_before is not None:
                    v_l[k] = v_before
            self._cache["sides"] = {"phi_l": phi_l, "phi_r": phi_r, "v_l": v_l, "v_r": self.dpsi, "M_r": M_r}
        return self._cache["sides"]

    @property
    def kinetic(self) -> np.ndarray:
        """T [J] at each record."""
        if "T" not in self._cache:
            self._cache["T"] = self.chain.kinetic_energy(self.psi, self.dpsi)
        return self._cache["T"]

    @property
    def dissipated(self) -> np.ndarray:
        """The energy lost in the stops' impacts so far [J] (0 for restitution 1)."""
        if "lost" not in self._cache:
            loss = np.zeros(self.t.size)
            for k, (_, _, v_before, _) in self.event_rows.items():
                if v_before is not None:
                    loss[k] = float(self.chain.kinetic_energy(self.psi[k], np.asarray(v_before))) - self.kinetic[k]
            self._cache["lost"] = np.cumsum(loss)
        return self._cache["lost"]

    @property
    def damping_work(self) -> np.ndarray:
        """The dampers' dissipated work int c |dpsi|^2 dt so far [J] (0 undamped)."""
        if "damped" not in self._cache:
            c = self.zfold.damping_coefficient
            s = self._sides()
            if c == 0.0:
                self._cache["damped"] = np.zeros(self.t.size)
            else:
                self._cache["damped"] = _trapezoid(self.t, c * np.sum(s["v_l"] ** 2, axis=1),
                                                   c * np.sum(s["v_r"] ** 2, axis=1))
        return self._cache["damped"]

    @property
    def base(self) -> np.ndarray:
        """The clamp's reaction on the tube at each record, (F_x, F_y [N], M [N m] about
        the root): :meth:`tubefold.deploy.mechanics.Chain.base_reaction` with the first
        fold's moment of the depart side plus its damper's."""
        if "base" not in self._cache:
            tau1 = self._sides()["M_r"][:, 0] + self.zfold.damping_coefficient * self.dpsi[:, 0]
            self._cache["base"] = self.chain.base_reaction(self.psi, self.dpsi, self.ddpsi, tau1, self.zfold.gravity)
        return self._cache["base"]

    def base_peaks(self) -> dict:
        """The largest |F| [N], |F_x|, |F_y| and |M| [N m] of the base reaction."""
        b = self.base
        return {"force": float(np.max(np.hypot(b[:, 0], b[:, 1]))), "force_x": float(np.max(np.abs(b[:, 0]))),
                "force_y": float(np.max(np.abs(b[:, 1]))), "moment": float(np.max(np.abs(b[:, 2])))}

    def collapse(self) -> dict:
        """The base moment against 2 M_w(p(t)) (:func:`tubefold.deploy.criteria.collapse`)."""
        from .criteria import collapse

        return collapse(self.t, self.base[:, 2], self.wrinkling_moment())

    def crossing(self) -> Optional[dict]:
        """The first crossing of non-neighbouring segments (:func:`tubefold.deploy.criteria.crossings`)."""
        if "crossing" not in self._cache:
            from .criteria import crossings

            self._cache["crossing"] = crossings(self.chain, self.t, self.psi, self.zfold.radius)
        return self._cache["crossing"]

    def tip_speed(self, time: Optional[float] = None) -> float:
        """|velocity of the free end| [m/s] at the record nearest ``time`` (default the deployment)."""
        k = self.record_at(time)
        return float(np.hypot(*self.chain.tip_velocity(self.psi[k], self.dpsi[k])))

    # ---------------------------------------------------------------- energy
    def pressure_work(self) -> np.ndarray:
        """int p_gauge dV [J] at each record: at constant p, p sum_j (V_j(phi_j) -
        V_j(phi0_j)) (both halves of every fold); with a gas, the trapezoidal rule over
        the records of sum_j p_j dV_j/dphi dphi_j/dt."""
        if "Wp" not in self._cache:
            z = self.zfold
            if not z.has_gas:
                law = kink_law(z)
                x = np.minimum(np.abs(self.phi), law.phi_max)
                v0 = law.volume(np.abs(z.initial_phi()))
                self._cache["Wp"] = z.pressure * 2.0 * np.sum(law.volume(x) - v0, axis=-1)
            else:
                fv, s = FoldVolumes(z, None), self._sides()
                p = np.maximum(self.pressure, 0.0)  # gauge p <= 0: the slack tube takes no work
                left = np.sum(p * fv.arrays(s["phi_l"])[1] * 0.5 * s["v_l"], axis=1)
                right = np.sum(p * fv.arrays(s["phi_r"])[1] * 0.5 * s["v_r"], axis=1)
                self._cache["Wp"] = _trapezoid(self.t, left, right)
        return self._cache["Wp"]

    def law_work(self) -> np.ndarray:
        """The work of the regularized joint laws on the chain [J]: the pressure's work
        plus the ramp's (:meth:`ramp_work`)."""
        return self.pressure_work() + self.ramp_work()

    def ramp_work(self) -> np.ndarray:
        """The ramp's share of the law's work [J] (below phi_reg the joint's M is not
        -(p/2) dV/dphi; docs/theory.md §13): at constant p in closed form (the folds'
        potential's change minus the pressure's work), with a gas by the trapezoidal rule
        of -sum_j dpsi_j (M_j + (p_j/2) dV_j/dphi)."""
        if "Wr" not in self._cache:
            z = self.zfold
            if not z.has_gas:
                pot0 = np.sum(fold_potential(z, z.initial_phi()))
                law = pot0 - np.sum(fold_potential(z, self.phi), axis=-1)
                self._cache["Wr"] = law - self.pressure_work()
            else:
                jl, s = fold_laws(z), self._sides()
                p = np.maximum(self.pressure, 0.0)

                def power(phi, v):
                    vals = jl.evaluate(np.clip(phi, -jl.phi_max, jl.phi_max), 1.0)
                    return -np.sum(v * p * (vals.moment + 0.5 * vals.volume_rate), axis=1)

                self._cache["Wr"] = _trapezoid(self.t, power(s["phi_l"], s["v_l"]), power(s["phi_r"], s["v_r"]))
        return self._cache["Wr"]

    def gravity_energy(self) -> np.ndarray:
        """U_g(t) - U_g(0) [J]."""
        g = self.zfold.gravity
        if not self.zfold.has_gravity:
            return np.zeros(self.t.size)
        U = self.chain.gravity_potential(self.psi, g)
        return U - U[0]

    def balance(self) -> np.ndarray:
        """T + D + L + dU_g - W_p - W_ramp [J] at each record (0 but for the integrator's error)."""
        return (self.kinetic + self.damping_work + self.dissipated + self.gravity_energy()
                - self.pressure_work() - self.ramp_work())

    def energy(self) -> dict:
        """The energy book at the end [J]: each piece (module docstring) and the
        balance's error relative to the pressure's work, at the end (``rel_error``) and
        the largest over the run (``max_rel_error``, against the largest |W_p|); with a
        gas, ``gas``: its own book."""
        Wp = self.pressure_work()
        res = self.balance()
        scale = float(np.max(np.abs(Wp))) or 1.0
        out = {
            "kinetic_J": float(self.kinetic[-1]),
            "damping_J": float(self.damping_work[-1]),
            "dissipated_J": float(self.dissipated[-1]),
            "gravity_J": float(self.gravity_energy()[-1]),
            "pressure_work_J": float(Wp[-1]),
            "ramp_work_J": float(self.ramp_work()[-1]),
            "residual_J": float(res[-1]),
            "rel_error": abs(float(res[-1])) / (abs(float(Wp[-1])) or 1.0),
            "max_rel_error": float(np.max(np.abs(res))) / scale,
        }
        if self.gas is not None:
            out["gas"] = self.gas_energy()
        return out

    def gas_energy(self) -> dict:
        """The gas's book [J]: the supplied enthalpy (by the trapezoidal rule of the
        recorded mdot c_p T_s, and the gas model's own), the change of its internal
        energy U - U0, int p_abs dV (trapezoidal over the folds' volumes at their pressures,
        and the gas model's own),
        and the heat ``Q = dU + W - H`` the isothermal model exchanges (0 adiabatic)."""
        from .loads import control_volume

        z, g = self.zfold, self.gas
        cv = control_volume(z)
        c_p = cv.gas.cp
        T_s = z.supply_temperature if z.supply_temperature is not None else z.gas_temperature
        H = _trapezoid(self.t, c_p * T_s * g["mdot"], c_p * T_s * g["mdot"])
        fv, s = FoldVolumes(z, None), self._sides()
        p_abs = self.pressure + z.ambient_pressure  # each fold's halves at their segments' mean
        w_l = np.sum(p_abs * fv.arrays(s["phi_l"])[1] * 0.5 * s["v_l"], axis=1)
        w_r = np.sum(p_abs * fv.arrays(s["phi_r"])[1] * 0.5 * s["v_r"], axis=1)
        W = _trapezoid(self.t, w_l, w_r)
        dU = g["internal_energy"] - g["internal_energy"][0]
        return {"supplied_enthalpy_J": float(H[-1]), "supplied_enthalpy_model_J": float(g["supplied_enthalpy"][-1]),
                "internal_energy_change_J": float(dU[-1]), "work_J": float(W[-1]),
                "work_model_J": float(g["work"][-1]), "heat_J": float(dU[-1] + W[-1] - H[-1])}

    # ---------------------------------------------------------------- summary
    def summary(self) -> dict:
        """The main numbers (JSON values; None for what does not apply): the keys of
        :meth:`Results.summary_core`, the energy book, the FMU calls, the gas's."""
        e = self.energy()
        out = self.summary_core(e, {k: v for k, v in e.items() if k != "gas"}, int(self.fmu_calls))
        if self.gas is not None:
            out["gas"] = {**self.gas_summary(), **self.gas_energy()}
        return out

    def histories(self) -> list[tuple[str, str, np.ndarray]]:
        """Every history as (name, unit, values per record): t, each fold's phi, dphi/dt,
        M and p, the base reaction, the energy book's pieces, the gas's state."""
        cols = fold_columns(self.t, self.phi, self.dpsi, self.moments, self.pressure)
        b = self.base
        cols += [("base_Fx", "N", b[:, 0]), ("base_Fy", "N", b[:, 1]), ("base_M", "N m", b[:, 2]),
                 ("kinetic", "J", self.kinetic), ("damping_work", "J", self.damping_work),
                 ("impact_loss", "J", self.dissipated), ("gravity_energy", "J", self.gravity_energy()),
                 ("pressure_work", "J", self.pressure_work()), ("ramp_work", "J", self.ramp_work()),
                 ("balance", "J", self.balance())]
        return cols + gas_columns(self.gas)

    def at(self, times: Sequence[float]) -> np.ndarray:
        """psi at the communication points nearest to ``times``."""
        idx = np.clip(np.searchsorted(self.t, times), 0, self.t.size - 1)
        return self.psi[idx]

    def mechanical_energy(self) -> np.ndarray:
        """T + sum_j V(phi_j) + dU_g [J] at each record: what is left to dissipate
        (at the scene's pressure; with a gas at each record's)."""
        p = None if not self.zfold.has_gas else self.pressure
        return self.kinetic + np.sum(fold_potential(self.zfold, self.phi, p), axis=-1) + self.gravity_energy()

    @property
    def band_energy(self) -> float:
        """V(settle_tol) [J] at the scene's pressure."""
        return float(fold_potential(self.zfold, self.settle_tol))


def write_columns(cols: Sequence[tuple[str, str, np.ndarray]], path: str | Path, fmt: str = "parquet") -> Path:
    """Write the histories ``cols`` ((name, unit, values per record), ...) to ``path``
    (its suffix set to ``.parquet`` or ``.csv`` by ``fmt``); Parquet with the units in
    the schema's metadata (needs pyarrow), CSV with the units in the header (``name
    [unit]``)."""
    if fmt == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        out = Path(path).with_suffix(".parquet")
        fields = [pa.field(n, pa.float64(), metadata={"unit": u}) for n, u, _ in cols]
        table = pa.Table.from_arrays([pa.array(np.asarray(v, dtype=float)) for _, _, v in cols],
                                     schema=pa.schema(fields, metadata={"units": json.dumps(
                                         {n: u for n, u, _ in cols})}))
        pq.write_table(table, out)
        return out
    if fmt != "csv":
        raise ValueError(f"format must be parquet or csv, got {fmt!r}")
    out = Path(path).with_suffix(".csv")
    data = np.column_stack([np.asarray(v, dtype=float) for _, _, v in cols])
    with open(out, "w", encoding="utf-8") as f:
        f.write(",".join(f"{n} [{u}]" for n, u, _ in cols) + "\n")
        for row in data:
            f.write(",".join(repr(float(x)) for x in row) + "\n")
    return out
