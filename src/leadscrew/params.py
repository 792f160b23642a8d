"""The drive: one immutable set of physical parameters and what follows from it.

A :class:`Drive` holds the parameters of the chapter's models in SI units (the lead angle
in degrees, ``lam_deg``). Table 7.1 of the chapter is the built-in default; the
parameters the table leaves open are set to the values of the chapter's examples
(see :data:`DEFAULTS`). Fields may also be NumPy arrays of a common broadcast shape:
such a *batched* drive evaluates every derived quantity and every linear model over
a whole grid of designs at once, which is how the stability maps stay fast.
"""

from __future__ import annotations

import difflib
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ParameterError

__all__ = ["Drive", "DEFAULTS", "UNITS", "DESCRIPTIONS", "DERIVED", "PARAMETER_NAMES"]

#: Built-in default drive: Table 7.1 plus the chapter's example values for the rest.
#: ``m = 5`` kg is the mass of Figs. 7.1, 7.15 and 7.17; ``kc = 2e7`` N/m the contact
#: stiffness of Fig. 7.15; ``m1 = 0.232`` kg the screw mass of Sect. 7.5. The chapter
#: varies ``cc``, ``k1`` and ``c1``; we take ``cc = 100`` N s/m (Figs. 7.9, 7.11),
#: ``k1 = 1e8`` N/m (a stiff support, the upper end of Fig. 7.17) and ``c1 = 100`` N s/m
#: (the middle row of Fig. 7.18). The friction law beyond the chapter defaults to its
#: constant coefficient: ``v_s = mu_v = 0``, and ``mu_s`` here is the value of the default
#: drive, since a drive whose ``mu_s`` is not given takes it equal to ``mu`` (see
#: :class:`Drive`).
DEFAULTS: dict[str, float] = {
    "rm": 5.18e-3,
    "lam_deg": 5.57,
    "I": 3.12e-6,
    "k": 1.0,
    "c": 20e-5,
    "T0": 0.0,
    "R": 100.0,
    "mu": 0.218,
    "Omega": 40.0,
    "F0": 0.0,
    "m": 5.0,
    "kc": 2e7,
    "cc": 100.0,
    "m1": 0.232,
    "k1": 1e8,
    "c1": 100.0,
    "mu_s": 0.218,
    "v_s": 0.0,
    "mu_v": 0.0,
}

#: Unit of every parameter (SI; the lead angle in degrees).
UNITS: dict[str, str] = {
    "rm": "m",
    "lam_deg": "deg",
    "I": "kg m^2",
    "k": "N m/rad",
    "c": "N m s/rad",
    "T0": "N m",
    "R": "N",
    "mu": "-",
    "Omega": "rad/s",
    "F0": "N",
    "m": "kg",
    "kc": "N/m",
    "cc": "N s/m",
    "m1": "kg",
    "k1": "N/m",
    "c1": "N s/m",
    "mu_s": "-",
    "v_s": "m/s",
    "mu_v": "s/m",
}

#: Unit ("-": dimensionless) and one-line meaning of every derived quantity of
#: :meth:`Drive.derived` but the flag ``self_locking``.
DERIVED: dict[str, tuple[str, str]] = {
    "s": ("-", "sgn(R Omega): +1 when the load acts along the nut's motion"),
    "xi0": ("-", "(mu_ss s - tan lam) / (1 + mu_ss s tan lam), eq. (7.3)"),
    "r10": ("-", "-sin(lam) + mu_ss s cos(lam)"),
    "r20": ("-", "cos(lam) + mu_ss s sin(lam)"),
    "kbar_c": ("N m/rad", "scaled contact stiffness rm^2 sin^2(lam) kc, eq. (7.14)"),
    "cbar_c": ("N m s/rad", "scaled contact damping rm^2 sin^2(lam) cc, eq. (7.15)"),
    "mbar": ("kg m^2", "scaled nut mass rm^2 tan^2(lam) m, eq. (7.16)"),
    "G0": ("kg m^2", "I - xi0 tan(lam) m rm^2, eq. (7.23)"),
    "u10": ("rad", "screw-angle offset at steady sliding, eq. (7.2)"),
    "u20": ("m", "axial screw offset at steady sliding, (R - F0 s) / k1"),
    "N0": ("N", "normal contact force at steady sliding, (R - F0 s) / r20"),
    "delta0": ("m", "thread compression at steady sliding, N0 / kc"),
    "v_ss": ("m/s", "sliding velocity along the thread at steady sliding"),
    "mu_ss": ("-", "friction coefficient mu(v_ss)"),
    "dmu_ss": ("s/m", "its slope mu'_ss"),
}

#: One-line meaning of every parameter.
DESCRIPTIONS: dict[str, str] = {
    "rm": "mean thread radius",
    "lam_deg": "lead (helix) angle",
    "I": "screw and motor rotor inertia",
    "k": "rotational stiffness between motor and screw",
    "c": "rotational damping of the screw supports",
    "T0": "Coulomb torque of the bearings",
    "R": "axial load on the nut (sign matters)",
    "mu": "thread friction coefficient",
    "Omega": "motor speed, theta_i = Omega t (sign matters)",
    "F0": "Coulomb friction of the nut guide",
    "m": "nut and carried mass",
    "kc": "thread contact stiffness (along the thread normal)",
    "cc": "thread contact damping",
    "m1": "axial mass of the screw",
    "k1": "axial stiffness of the screw supports",
    "c1": "axial damping of the screw supports",
    "mu_s": "breakaway (static) thread friction coefficient; follows mu unless given",
    "v_s": "Stribeck velocity of the thread friction (0: no Stribeck decay)",
    "mu_v": "viscous slope of the thread friction coefficient",
}

PARAMETER_NAMES: tuple[str, ...] = tuple(DEFAULTS)

_POSITIVE = ("rm", "I", "k", "m", "kc", "m1", "k1")
_NON_NEGATIVE = ("c", "cc", "c1", "T0", "F0", "mu", "v_s", "mu_v")
_NONZERO = ("R", "Omega")

#: Largest and smallest nonzero magnitude a parameter may take (SI units). Beyond them
#: the coefficients of the characteristic polynomials (products of up to eight
#: parameters) overflow or underflow double precision and no verdict is meaningful.
MAX_MAGNITUDE = 1e30
MIN_MAGNITUDE = 1e-30
_SCALES = ("rm", "lam_deg", "I", "k", "m", "kc", "m1", "k1")


def unknown_name_error(name: str, valid: tuple[str, ...], what: str = "parameter") -> ParameterError:
    """Build the error for an unknown name, suggesting the closest valid one."""
    close = difflib.get_close_matches(name, valid, n=1, cutoff=0.4)
    hint = f"; did you mean {close[0]!r}?" if close else f"; valid names: {', '.join(valid)}"
    return ParameterError(name, f"unknown {what}{hint}")


def _some(cond: Any) -> bool:
    """Whether any entry of a NumPy condition holds (a 0-d one is tested directly: ``np.any`` costs
    ~3 us through its Python wrapper, and a drive's rules test ~70 conditions)."""
    return bool(cond.any()) if cond.ndim else bool(cond)


def _every(cond: Any) -> bool:
    """Whether every entry of a NumPy condition holds (see :func:`_some`)."""
    return bool(cond.all()) if cond.ndim else bool(cond)


def _as_real_array(name: str, value: Any) -> np.ndarray:
    """``value`` as a non-empty float array, or ParameterError naming ``name`` and the rule."""
    if isinstance(value, (bool, np.bool_, str, bytes, Mapping)) or value is None:
        raise ParameterError(name, f"must be a real number or an array of them, got {type(value).__name__} "
                             f"{value!r:.60}")
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError, OverflowError):
        raise ParameterError(name, "must be a real number or a rectangular array of them "
                             "(ragged or mixed input)") from None
    if arr.dtype.kind == "c" or arr.dtype.kind not in "iuf":
        if arr.dtype.kind == "O":
            try:
                arr = np.asarray(value, dtype=float)
            except (ValueError, TypeError, OverflowError):
                raise ParameterError(name, f"must be a real number or a rectangular array of them, "
                                     f"got {value!r:.60}") from None
        else:
            what = "complex" if arr.dtype.kind == "c" else str(arr.dtype)
            raise ParameterError(name, f"must be real, got a {what} value")
    try:
        arr = arr.astype(float)
    except (ValueError, TypeError, OverflowError):
        raise ParameterError(name, "must be a real number within double precision") from None
    if arr.size == 0:
        raise ParameterError(name, "must hold at least one value, got an empty array")
    return arr


def _describe(value: np.ndarray) -> str:
    return repr(float(value)) if value.ndim == 0 else f"array with min {float(value.min())!r}"


#: Largest design file read, [B].
_MAX_DESIGN_BYTES = 1 << 20


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _prefixed(exc: ParameterError, prefix: str) -> ParameterError:
    return ParameterError(prefix + exc.name, exc.rule)


@dataclass(frozen=True, init=False, eq=False)
class Drive:
    """Physical parameters of a lead screw drive (the symbols of Table 7.1 of the chapter).

    Every argument is keyword-only and optional; omitted ones take the built-in
    default (:data:`DEFAULTS`, Table 7.1 of the chapter). Values may be floats or
    arrays that broadcast together (a batched drive for vectorized analysis).

    Parameters
    ----------
    rm : float, [m]
        Mean thread radius.
    lam_deg : float, [deg]
        Lead (helix) angle, in (0, 90).
    I : float, [kg m^2]
        Inertia of the screw and the motor rotor.
    k : float, [N m/rad]
        Rotational stiffness between motor and screw.
    c : float, [N m s/rad]
        Rotational damping of the screw supports.
    T0 : float, [N m]
        Coulomb torque of the bearings (magnitude).
    R : float, [N]
        Axial load on the nut; its sign relative to ``Omega`` matters.
    mu : float, [-]
        Thread friction coefficient, ``0 <= mu < cot(lam)``.
    Omega : float, [rad/s]
        Motor speed; the motor angle is ``Omega * t``.
    F0 : float, [N]
        Coulomb friction of the nut guide (magnitude), ``F0 < |R|``.
    m : float, [kg]
        Mass of the nut and what it carries.
    kc : float, [N/m]
        Thread contact stiffness along the thread normal.
    cc : float, [N s/m]
        Thread contact damping.
    m1 : float, [kg]
        Axial mass of the screw.
    k1 : float, [N/m]
        Axial stiffness of the screw supports.
    c1 : float, [N s/m]
        Axial damping of the screw supports.
    mu_s : float, [-], optional
        Breakaway (static) friction coefficient of the threads, ``mu_s >= mu``. When
        it is not given it *follows* ``mu``: it equals ``mu``, also after
        :meth:`replace` changes ``mu`` (so ``Drive(mu=0.3)`` is valid on its own).
    v_s : float, [m/s]
        Stribeck velocity, ``>= 0``: the coefficient falls from ``mu_s`` towards ``mu``
        as ``exp(-(|v| / v_s)^2)``; 0 means no Stribeck decay.
    mu_v : float, [s/m]
        Viscous slope of the coefficient, ``>= 0``: ``mu(v)`` rises by ``mu_v |v|``.

    Notes
    -----
    The thread friction coefficient depends on the sliding speed along the thread
    ``|v|`` [m/s] (:meth:`mu_at`); with the defaults it is the chapter's constant
    ``mu``. Every steady-sliding formula uses ``mu_ss = mu(v_ss)`` (:attr:`mu_ss`).

    Raises
    ------
    ParameterError
        If a name is unknown or a value breaks a rule of the models; the message
        names the parameter and the rule.

    Examples
    --------
    >>> from leadscrew import Drive
    >>> drive = Drive(m=15.0).replace(kc=1e6)
    >>> drive.self_locking
    True
    """

    rm: Any
    lam_deg: Any
    I: Any  # noqa: E741 (the chapter's symbol)
    k: Any
    c: Any
    T0: Any
    R: Any
    mu: Any
    Omega: Any
    F0: Any
    m: Any
    kc: Any
    cc: Any
    m1: Any
    k1: Any
    c1: Any
    mu_s: Any
    v_s: Any
    mu_v: Any

    def __init__(self, **values: Any) -> None:
        for name in values:
            if name not in DEFAULTS:
                raise unknown_name_error(name, PARAMETER_NAMES)
        merged = {**DEFAULTS, **values}
        # mu_s not given: it follows mu (also through replace(), see given)
        object.__setattr__(self, "_mu_s_given", "mu_s" in values)
        if "mu_s" not in values:
            merged["mu_s"] = merged["mu"]
        for name in PARAMETER_NAMES:
            arr = _as_real_array(name, merged[name])
            object.__setattr__(self, name, float(arr) if arr.ndim == 0 else arr)
        self._validate()

    def _validate(self) -> None:
        try:
            np.broadcast_shapes(*(np.shape(getattr(self, n)) for n in PARAMETER_NAMES))
        except ValueError:
            raise ParameterError(
                "shape", "array-valued parameters must broadcast to one shape"
            ) from None
        for name in PARAMETER_NAMES:
            v = np.asarray(getattr(self, name))
            if not _every(np.isfinite(v)):
                raise ParameterError(name, "must be finite (NaN and infinity are not valid)")
            mag = np.abs(v)
            if _some(mag > MAX_MAGNITUDE):
                raise ParameterError(
                    name, f"magnitude must be at most {MAX_MAGNITUDE:g}, got {float(mag.max()):g}: beyond, "
                    "the models' coefficients overflow double precision")
            if name in _SCALES and _some((mag < MIN_MAGNITUDE) & (mag > 0)):
                raise ParameterError(
                    name, f"magnitude must be at least {MIN_MAGNITUDE:g}, got {float(mag[mag > 0].min()):g}: "
                    "below, the models' coefficients underflow double precision")
        for name in _POSITIVE:
            v = np.asarray(getattr(self, name))
            if _some(v <= 0):
                raise ParameterError(name, f"must be positive, got {_describe(v)}")
        for name in _NON_NEGATIVE:
            v = np.asarray(getattr(self, name))
            if _some(v < 0):
                raise ParameterError(name, f"must be non-negative, got {_describe(v)}")
        lam = np.asarray(self.lam_deg)
        if _some((lam <= 0) | (lam >= 90)):
            raise ParameterError("lam_deg", f"must lie in (0, 90) degrees, got {_describe(lam)}")
        for name in _NONZERO:
            v = np.asarray(getattr(self, name))
            if _some(v == 0):
                raise ParameterError(
                    name,
                    "must be nonzero: the sliding direction s = sgn(R*Omega) is undefined "
                    "at R = 0 or Omega = 0",
                )
        cot = 1.0 / np.tan(np.radians(lam))
        mu = np.asarray(self.mu)
        bad = mu >= cot
        if _some(bad):
            mu_b = float(np.broadcast_to(mu, bad.shape)[bad].flat[0]) if bad.ndim else float(mu)
            cot_b = float(np.broadcast_to(cot, bad.shape)[bad].flat[0]) if bad.ndim else float(cot)
            raise ParameterError(
                "mu",
                f"mu={mu_b:g} violates mu < cot(lam) = {cot_b:.4g}; the chapter's models "
                "assume it (det K changes sign beyond)",
            )
        if _some(np.asarray(self.mu_s) < mu):
            raise ParameterError(
                "mu_s", f"must be >= mu (the breakaway coefficient is not below the sliding one), "
                f"got {_describe(np.asarray(self.mu_s))} with mu {_describe(mu)}"
            )
        bad = np.asarray(self.mu_ss) >= cot
        if _some(bad):
            name = "mu_v" if _some(np.asarray(self.mu_v) > 0) else "mu_s"
            raise ParameterError(
                name, f"the steady-sliding coefficient mu_ss = mu(v_ss) reaches cot(lam) "
                f"(min {float(np.min(cot)):.4g}); the models assume mu_ss < cot(lam)"
            )
        F0, R = np.asarray(self.F0), np.asarray(self.R)
        if _some(F0 >= np.abs(R)):
            raise ParameterError(
                "F0",
                f"must be smaller than |R| = {_describe(np.abs(R))}: otherwise the load cannot "
                "overcome the nut-guide friction and steady sliding does not exist",
            )

    # ------------------------------------------------------------------ basics
    @cached_property
    def shape(self) -> tuple[int, ...]:
        """Broadcast shape of the parameters (``()`` for a single drive)."""
        return np.broadcast_shapes(*(np.shape(getattr(self, n)) for n in PARAMETER_NAMES))

    def replace(self, **changes: Any) -> Drive:
        """Return a copy with some parameters changed (units as in the constructor).

        Parameters
        ----------
        **changes
            New values by parameter name, e.g. ``kc=2e5`` [N/m].

        Raises
        ------
        ParameterError
            For an unknown name (the closest valid one is suggested) or a value that
            breaks a rule.
        """
        return Drive(**{**self.given(), **changes})

    def given(self) -> dict[str, Any]:
        """The parameters as given, the mapping that rebuilds this drive: ``Drive(**d.given()) == d``.

        Unlike :meth:`as_dict` it leaves out ``mu_s`` when that follows ``mu``, so a
        rebuilt drive keeps following it (a sweep or box over ``mu`` moves ``mu_s`` too).

        Returns
        -------
        dict of str to float or ndarray
            SI units (``lam_deg`` in degrees).
        """
        values = self.as_dict()
        if not self._mu_s_given:
            del values["mu_s"]
        return values

    def as_dict(self) -> dict[str, Any]:
        """All parameters by name, SI units (``lam_deg`` in degrees)."""
        return {n: getattr(self, n) for n in PARAMETER_NAMES}

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Drive):
            return NotImplemented
        return all(np.array_equal(getattr(self, n), getattr(other, n)) for n in PARAMETER_NAMES)

    def __repr__(self) -> str:
        body = ", ".join(f"{n}={getattr(self, n)!r}" for n in PARAMETER_NAMES)
        return f"Drive({body})"

    def __getitem__(self, index: Any) -> Drive:
        """One design (or a sub-grid) of a batched drive, indexed over :attr:`shape`."""
        shape = self.shape
        return Drive(**{n: np.broadcast_to(v, shape)[index] for n, v in self.given().items()})

    # --------------------------------------------------------------- TOML files
    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> Drive:
        """Build a drive from a mapping; a ``drive`` sub-table is accepted too.

        Parameters
        ----------
        values : Mapping
            Parameter values by name (units as in the constructor), at top level or
            under the key ``"drive"``, not both.

        Raises
        ------
        ParameterError
            For a key that is not a parameter, a table other than ``drive``, keys both
            at top level and in ``drive``, or a value that is not a number.
        """
        if not isinstance(values, Mapping):
            raise ParameterError("design", f"must be a table of parameters, got {type(values).__name__}")
        where = ""
        if "drive" in values:
            others = [k for k in values if k != "drive"]
            if not isinstance(values["drive"], Mapping):
                raise ParameterError("drive", "must be a table ([drive]) of parameters, got a "
                                     f"{type(values['drive']).__name__}")
            if others:
                raise ParameterError(
                    others[0], "a design file holds the parameters either at top level or in the [drive] "
                    "table, not both: move it into [drive]")
            values, where = values["drive"], "drive."
        for key, value in values.items():
            if key not in DEFAULTS:
                if isinstance(value, Mapping):
                    raise ParameterError(f"{where}{key}", "unknown table; a design file has only the "
                                         "parameters, at top level or in [drive]")
                raise unknown_name_error(f"{where}{key}", PARAMETER_NAMES) if not where else \
                    _prefixed(unknown_name_error(key, PARAMETER_NAMES), where)
            if isinstance(value, (Mapping, list, tuple)) or not isinstance(value, (int, float)) \
                    or isinstance(value, bool):
                kind = ("a table" if isinstance(value, Mapping) else "an array"
                        if isinstance(value, (list, tuple)) else f"a {type(value).__name__}")
                raise ParameterError(f"{where}{key}", f"must be a number in a design file, got {kind}")
        return cls(**dict(values))

    @classmethod
    def load(cls, path: str | Path) -> Drive:
        """Read a design file (TOML, keys as the parameter names of :data:`DEFAULTS`, SI units).

        Missing keys take the defaults. The file may hold the keys at top level or
        in a ``[drive]`` table.

        Parameters
        ----------
        path : str or Path
            The design file.

        Raises
        ------
        ParameterError
            If the file does not exist, is not valid TOML or holds an invalid value.
        """
        if not str(path).strip():
            raise ParameterError("design", "needs a file name, got an empty one")
        path = Path(path)
        try:
            with path.open("rb") as fh:
                raw = fh.read(_MAX_DESIGN_BYTES + 1)
        except FileNotFoundError:
            raise ParameterError("design", f"file {str(path)!r} does not exist") from None
        except IsADirectoryError:
            raise ParameterError("design", f"{str(path)!r} is a directory, not a design file") from None
        except OSError as exc:
            raise ParameterError("design", f"cannot read {str(path)!r}: {exc.strerror or exc}") from None
        if len(raw) > _MAX_DESIGN_BYTES:
            raise ParameterError("design", f"{str(path)!r} is larger than {_MAX_DESIGN_BYTES} bytes; "
                                 "a design file holds 16 numbers")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise ParameterError("design", f"{str(path)!r} is not a text (UTF-8 TOML) file") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError("design", f"{str(path)!r} is not valid TOML ({_one_line(exc)})") from None
        except RecursionError:
            raise ParameterError("design", f"{str(path)!r} nests arrays or tables too deeply") from None
        try:
            return cls.from_mapping(data)
        except ParameterError as exc:
            raise ParameterError(exc.name, f"{exc.rule} (in {str(path)!r})") from None

    def save(self, path: str | Path) -> None:
        """Write the drive as a TOML design file; :meth:`load` reads it back exactly.

        Parameters
        ----------
        path : str or Path
            The file to write (each value is commented with its unit and meaning).
        """
        if self.shape != ():
            raise ParameterError("drive", "only a single drive (not a batch) can be saved")
        lines = ["# leadscrew design file: SI units, lead angle in degrees", "[drive]"]
        for n in PARAMETER_NAMES:
            line = f"{n} = {float(getattr(self, n))!r}  # [{UNITS[n]}] {DESCRIPTIONS[n]}"
            lines.append(line if n != "mu_s" or self._mu_s_given else "# " + line)
        Path(path).write_text("\n".join(lines) + "\n")

    # ---------------------------------------------------------- derived values
    @property
    def lam(self) -> Any:
        """Lead angle [rad]."""
        return np.radians(self.lam_deg)

    @property
    def tan_lam(self) -> Any:
        """tan(lam) [-]."""
        return np.tan(self.lam)

    @property
    def s(self) -> Any:
        """Sliding-direction sign s = sgn(R * Omega) [-]."""
        return np.sign(np.multiply(self.R, self.Omega))

    @property
    def self_locking(self) -> Any:
        """True when mu > tan(lam): the load cannot back-drive the screw."""
        return np.asarray(self.mu) > self.tan_lam if self.shape else bool(self.mu > self.tan_lam)

    # ----------------------------------------------- velocity-dependent friction
    def _stribeck_decay(self, speed: Any, exp: Any) -> Any:
        """exp(-(speed / v_s)^2) where v_s > 0, and 0 where v_s = 0 (no Stribeck term)."""
        on = np.asarray(self.v_s) > 0
        if on.ndim == 0:
            return exp(-((speed / float(self.v_s)) ** 2)) if on else 0.0
        return np.where(on, exp(-((speed / np.where(on, self.v_s, 1.0)) ** 2)), 0.0)

    def mu_at(self, speed: Any, *, exp: Any = np.exp) -> Any:
        """Thread friction coefficient at a sliding speed (the Stribeck law).

        ``mu(v) = mu + (mu_s - mu) exp(-(|v| / v_s)^2) + mu_v |v|``, without the middle
        term when ``v_s = 0``.

        Parameters
        ----------
        speed : float, array or CasADi expression, [m/s]
            Sliding speed along the thread, ``|v| >= 0``.
        exp : callable, optional
            The exponential to use (``casadi.exp`` for a symbolic speed).

        Returns
        -------
        same type as ``speed``, [-]
        """
        stribeck = np.subtract(self.mu_s, self.mu) * self._stribeck_decay(speed, exp)
        return self.mu + stribeck + self.mu_v * speed

    def dmu_at(self, speed: Any) -> Any:
        """Slope of the friction law d mu / d|v| at a sliding speed [s/m].

        ``-2 (mu_s - mu) (|v| / v_s^2) exp(-(|v| / v_s)^2) + mu_v``.

        Parameters
        ----------
        speed : float or array, [m/s]
            Sliding speed along the thread, ``|v| >= 0``.
        """
        on = np.asarray(self.v_s) > 0
        vs2 = np.where(on, np.square(self.v_s), 1.0)
        excess = np.subtract(self.mu_s, self.mu)
        return -2.0 * excess * (speed / vs2) * self._stribeck_decay(speed, np.exp) + self.mu_v

    @property
    def v_ss(self) -> Any:
        """Sliding velocity along the thread at steady sliding, rm Omega / cos(lam) [m/s]."""
        return self.rm * self.Omega / np.cos(self.lam)

    @cached_property
    def _constant_friction(self) -> bool:
        """Whether v_s = 0 and mu_v = 0 everywhere: then mu(v) is the constant mu, exactly.

        Cached, as :attr:`shape` (the drive does not change): every steady-sliding formula asks.
        """
        try:
            return not (np.any(np.asarray(self.v_s, dtype=float) > 0)
                        or np.any(np.asarray(self.mu_v, dtype=float) > 0))
        except (TypeError, ValueError):  # not plain numbers (e.g. enclosures): the general law
            return False

    @property
    def mu_ss(self) -> Any:
        """Friction coefficient at steady sliding, mu(|v_ss|) [-]; equals mu with the defaults."""
        return self.mu if self._constant_friction else self.mu_at(np.abs(self.v_ss))

    @property
    def dmu_ss(self) -> Any:
        """Slope of the friction law at steady sliding, mu'_ss = d mu / d|v| at |v_ss| [s/m].

        Negative on the falling (Stribeck) branch: negative damping.
        """
        return 0.0 if self._constant_friction else self.dmu_at(np.abs(self.v_ss))

    @property
    def has_slope(self) -> bool:
        """Whether mu'_ss is nonzero anywhere (then the linear model depends on the sliding law)."""
        return bool(np.any(self.dmu_ss != 0))

    @property
    def velocity_dependent(self) -> bool:
        """Whether mu(v) varies with the speed anywhere (else the slip friction is the constant mu)."""
        stribeck = (np.asarray(self.v_s) > 0) & (np.asarray(self.mu_s) > np.asarray(self.mu))
        return bool(np.any(stribeck) or np.any(np.asarray(self.mu_v) > 0))

    def without_slope(self) -> Drive:
        """The same drive with a constant friction coefficient equal to mu_ss (so mu'_ss = 0).

        The reference of the negative-slope mechanism: analysed with this drive, the
        linear model is the one with the slope term removed at the same mu_ss.
        """
        return self.replace(mu=self.mu_ss, mu_s=self.mu_ss, v_s=0.0, mu_v=0.0)

    # ------------------------------------------------- steady-sliding quantities
    @property
    def r10(self) -> Any:
        """r10 = -sin(lam) + mu_ss s cos(lam) [-]."""
        return -np.sin(self.lam) + self.mu_ss * self.s * np.cos(self.lam)

    @property
    def r20(self) -> Any:
        """r20 = cos(lam) + mu_ss s sin(lam) [-]."""
        return np.cos(self.lam) + self.mu_ss * self.s * np.sin(self.lam)

    @property
    def xi0(self) -> Any:
        """xi0 = (mu_ss s - tan lam) / (1 + mu_ss s tan lam), eq. (7.3) with mu_ss [-]."""
        t = self.tan_lam
        return (self.mu_ss * self.s - t) / (1.0 + self.mu_ss * self.s * t)

    @property
    def kbar_c(self) -> Any:
        """Scaled contact stiffness rm^2 sin^2(lam) kc, eq. (7.14) [N m/rad]."""
        return self.rm**2 * np.sin(self.lam) ** 2 * self.kc

    @property
    def cbar_c(self) -> Any:
        """Scaled contact damping rm^2 sin^2(lam) cc, eq. (7.15) [N m s/rad]."""
        return self.rm**2 * np.sin(self.lam) ** 2 * self.cc

    @property
    def mbar(self) -> Any:
        """Scaled nut mass rm^2 tan^2(lam) m, eq. (7.16) [kg m^2]."""
        return self.rm**2 * self.tan_lam**2 * self.m

    @property
    def G0(self) -> Any:
        """G0 = I - xi0 tan(lam) m rm^2, eq. (7.23) [kg m^2]."""
        return self.I - self.xi0 * self.tan_lam * self.m * self.rm**2

    @property
    def N0(self) -> Any:
        """Normal contact force at steady sliding, (R - F0 s) / r20 [N]."""
        return (self.R - self.F0 * self.s) / self.r20

    @property
    def u10(self) -> Any:
        """Screw-angle offset at steady sliding, eq. (7.2) [rad]."""
        load = self.R - self.F0 * self.s
        return (-self.c * self.Omega - self.rm * self.xi0 * load - self.T0 * self.s) / self.k

    @property
    def u20(self) -> Any:
        """Axial screw offset at steady sliding, (R - F0 s) / k1 [m] (support and 3-DOF models)."""
        return (self.R - self.F0 * self.s) / self.k1

    @property
    def delta0(self) -> Any:
        """Thread compression at steady sliding, N0 / kc [m] (compliant threads)."""
        return self.N0 / self.kc

    def derived(self) -> dict[str, Any]:
        """The derived quantities by name (units and meanings in :data:`DERIVED`)."""
        names = ("self_locking", "s", "xi0", "r10", "r20", "kbar_c", "cbar_c", "mbar", "G0",
                 "u10", "u20", "N0", "delta0", "v_ss", "mu_ss", "dmu_ss")
        return {n: getattr(self, n) for n in names}
