"""backstep: provably input- and output-bounded backstepping controllers, from Python.

Design a strict-feedback plant's controller from a spec, evaluate its laws on NumPy arrays,
run scenarios in closed loop, sweep and tune their designs, all through backstep's Rust
crates (no subprocess, no files unless asked)::

    import backstep
    design = backstep.Design.from_file("specs/paper.toml")
    values = design.eval(x, u, yd, k, p1=100.0, p2=0.1, u_min=-0.5, u_max=0.75)
    sim = backstep.simulate(backstep.Scenario.from_file("scenarios/paper_tracking.toml"))

Every error is a :class:`backstep.Error`, a ``ValueError``: :class:`SpecError`,
:class:`ScenarioError` and :class:`DomainError` (with ``.points``) tell the kinds apart, and
the messages are the CLI's, naming the file, the key and the line.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from ._native import DomainError, Error, ScenarioError, SpecError

__version__: str = _native.__version__

__all__ = [
    "Design",
    "DomainError",
    "Error",
    "Run",
    "Scenario",
    "ScenarioError",
    "Simulation",
    "SpecError",
    "certify",
    "explore",
    "export_fmu",
    "merge",
    "simulate",
    "tune",
    "__version__",
]

PathLike = Union[str, "os.PathLike[str]"]


def _read(path: PathLike, what: str) -> str:
    try:
        return Path(path).read_text(encoding="utf-8")
    except OSError as error:
        raise Error(f"cannot read {what} {os.fspath(path)}: {error.strerror or error}") from None


class Design:
    """A plant's design: both laws of a strict-feedback spec, compiled to native code.

    Make one with :meth:`from_file`, :meth:`from_toml` or :meth:`from_dynamics`.
    """

    __slots__ = ("_native",)

    def __init__(self, native: _native.NativeDesign) -> None:
        self._native = native

    @classmethod
    def from_file(cls, path: PathLike) -> "Design":
        """Designs the spec file at ``path`` (the TOML format of ``backstep expand``)."""
        return cls(_native.NativeDesign.from_toml(_read(path, "the spec"), os.fspath(path)))

    @classmethod
    def from_toml(cls, text: str, name: str = "<string>") -> "Design":
        """Designs a spec from its TOML text; ``name`` names it in error messages."""
        return cls(_native.NativeDesign.from_toml(text, name))

    @classmethod
    def from_dynamics(
        cls,
        states: Sequence[str],
        dynamics: Mapping[str, str],
        *,
        input: str = "u",
        params: Optional[Mapping[str, float]] = None,
        gamma: float = 2.0,
        r: int = 1,
        name: str = "Plant",
        float: Optional[str] = None,
    ) -> "Design":
        """Designs a plant written in Python: each state's right-hand side x_i' in Rust
        expression syntax, as a spec file's ``[dynamics]`` table holds it::

            Design.from_dynamics(states=["x1", "x2"], input="u",
                                 dynamics={"x1": "x2 + a * x1 * x1", "x2": "u"},
                                 params={"a": 0.1})

        It is validated by the same rules as a spec file, so its messages name the key.
        """
        table = {
            "name": name,
            "states": list(states),
            "input": input,
            "gamma": gamma,
            "r": r,
            "params": dict(params or {}),
            "dynamics": dict(dynamics),
        }
        if float is not None:
            table["float"] = float
        return cls(_native.NativeDesign.from_toml(_toml(table), "<Design.from_dynamics>"))

    @property
    def name(self) -> str:
        """The plant's name (the generated struct's)."""
        return self._native.name

    @property
    def order(self) -> int:
        """The plant's order n."""
        return self._native.order

    @property
    def states(self) -> List[str]:
        """The state names, the output first."""
        return list(self._native.states)

    @property
    def inputs(self) -> List[str]:
        """The inputs' names: a block plant's several (docs/mimo.md), or the one."""
        return list(self._native.inputs)

    @property
    def is_block(self) -> bool:
        """Whether the plant has several inputs (a block plant, docs/mimo.md)."""
        return len(self._native.inputs) > 1

    @property
    def input(self) -> str:
        """The input's name."""
        return self._native.input

    @property
    def params(self) -> Dict[str, Optional[float]]:
        """The parameters with the spec's values (``None`` where the spec gives none)."""
        return dict(self._native.params)

    @property
    def gamma(self) -> float:
        """The exponent gamma of the actuator's h(u)."""
        return self._native.gamma

    @property
    def r(self) -> int:
        """The barrier exponent r of the constrained law."""
        return self._native.r

    @property
    def native(self) -> bool:
        """Whether the laws run as native code (else in the tape's interpreter)."""
        return self._native.native

    def compile(self) -> "Design":
        """Builds every law's native code now, and returns the design.

        The known laws' native code is built when the design is made. A spec with unknowns'
        adaptive laws are built at their first evaluation instead (most uses of a design
        never run them): about a second at order six, 10 ms for the paper's plant, paid by
        the first :meth:`eval`. Call this to pay it up front, before timing or serving.
        """
        self._native.compile()
        return self

    def expand(self) -> str:
        """The generated Rust, formatted, as ``backstep expand`` prints it."""
        return self._native.expand()

    def stats(self) -> Dict[str, Any]:
        """The operation counts per signal of both laws and the other figures of
        ``backstep stats --json``, as a dict."""
        return self._native.stats()

    def eval(
        self,
        x: Any,
        u: Any,
        yd: Any,
        k: Any,
        *,
        p1: Any,
        p2: Any,
        u_min: Any,
        u_max: Any,
        mode: str = "tracking",
        lo: Any = None,
        hi: Any = None,
        delta: Any = None,
        params: Optional[Mapping[str, float]] = None,
        theta_hat: Any = None,
        adaptation: Any = None,
    ) -> Dict[str, np.ndarray]:
        """Evaluates a law at every point of a batch.

        Arrays broadcast over their leading (batch) dimensions: ``x`` is ``(..., n)``,
        ``yd``, ``lo`` and ``hi`` are ``(..., n + 2)`` (the reference's and bounds' values
        and derivatives), ``k`` is ``(..., n + 1)``, and ``u``, ``p1``, ``p2``, ``u_min``,
        ``u_max`` and ``delta`` are scalars or ``(...)``. ``mode`` is ``"tracking"`` or
        ``"constrained"`` (the barrier law, which needs ``lo``, ``hi`` and ``delta``).
        ``params`` overrides the spec's parameter values.

        A spec with unknowns (:attr:`unknowns`, p of them) is evaluated by its adaptive law,
        as ``backstep eval`` evaluates it: ``adaptation`` (Gamma's diagonal, ``(..., p)``,
        each >= 0) is required, and ``theta_hat`` (``(..., p)``) defaults to the unknowns'
        parameter values; the result adds ``theta_hat_dot`` of shape ``(..., p)``. With
        ``adaptation`` 0 the adaptive law is the known law at params = theta_hat.

        Returns float64 arrays: ``phi``, ``eta``, ``eta_dot`` of shape ``(..., n)`` and
        ``rho``, ``u_c``, ``v``, ``v_dot`` of shape ``(...)``. A point outside the law's
        domain raises :class:`DomainError` listing every bad point; nothing is returned.

        A block plant's (several inputs, :attr:`is_block`; m inputs, L levels, n = L m
        states) takes ``x`` as ``(..., n)``, ``u`` as ``(..., m)``, ``yd``, ``lo`` and ``hi``
        as ``(..., m, L + 2)`` (a jet per output; NaN for an output the spec leaves
        unbounded), ``k`` as ``(..., L + 1, m)`` or ``(..., L + 1)`` (every channel alike),
        and ``p1``, ``p2``, ``u_min``, ``u_max`` and ``delta`` as ``(..., m)`` or one value
        for every input; it returns ``rho`` and ``u_c`` as ``(..., m)``. Each point is
        checked channel by channel, and every G_i regular at x.

        The first call on an adaptive spec builds its adaptive laws' native code (about a
        second at order six; :meth:`compile` builds it up front). A large batch may also take
        a few times the next one's time whatever the spec, most often a process's first: the
        kernel zeroes (and may compact, for huge pages) the fresh memory of the result; time
        more than one call, as ``bench/python/eval_speed.py`` does (docs/python.md).
        """
        if self.is_block:
            return self._eval_block(
                x, u, yd, k, (p1, p2, u_min, u_max), mode=mode, bounds=(lo, hi, delta), params=params
            )
        n = self.order
        unknowns = self.unknowns
        p = len(unknowns)
        # Every width comes from the design's one shape, never counted here.
        sizes = dict(self._native.sizes)
        if not unknowns and (theta_hat is not None or adaptation is not None):
            raise Error(
                f"theta_hat and adaptation are an adaptive law's, and {self.name} lists no "
                "unknown parameters"
            )
        if unknowns and adaptation is None:
            raise Error(
                f"{self.name} estimates {', '.join(unknowns)} (its `unknown`): its adaptive law "
                f"needs adaptation, Gamma's diagonal ({p} values >= 0; 0 holds an estimate)"
            )
        if unknowns and theta_hat is None:
            values = self._parameters(params)
            names = list(self.params)
            theta_hat = [values[names.index(name)] for name in unknowns]
        constrained = _mode(mode)
        if constrained:
            missing = [name for name, v in (("lo", lo), ("hi", hi), ("delta", delta)) if v is None]
            if missing:
                raise Error(f"mode 'constrained' needs {', '.join(missing)}")
        elif any(v is not None for v in (lo, hi, delta)):
            raise Error("lo, hi and delta are the constrained law's; pass mode='constrained'")
        vectors = {"x": (x, sizes["states"]), "yd": (yd, sizes["jet"]), "k": (k, sizes["gains"])}
        if unknowns:
            vectors.update({"theta_hat": (theta_hat, p), "adaptation": (adaptation, p)})
        scalars = {"u": u, "p1": p1, "p2": p2, "u_min": u_min, "u_max": u_max}
        if constrained:
            vectors.update({"lo": (lo, sizes["jet"]), "hi": (hi, sizes["jet"])})
            scalars["delta"] = delta
        arrays = {name: _floats(name, value) for name, (value, _) in vectors.items()}
        arrays.update({name: _floats(name, value) for name, value in scalars.items()})
        widths = {name: width for name, (_, width) in vectors.items()}
        for name, width in widths.items():
            shape = arrays[name].shape
            if len(shape) == 0 or shape[-1] != width:
                raise Error(
                    f"`{name}` has shape {shape}, but this order-{n} plant needs (..., {width})"
                )
        # Each input's batch dimensions: all of a scalar's, all but the last of a vector's.
        batches = {
            name: array.shape[:-1] if name in widths else array.shape
            for name, array in arrays.items()
        }
        return self._run_batch(mode, arrays, widths, batches, params, scalar=("rho", "u_c", "v", "v_dot"))

    def _eval_block(
        self,
        x: Any,
        u: Any,
        yd: Any,
        k: Any,
        actuator: Tuple[Any, Any, Any, Any],
        *,
        mode: str,
        bounds: Tuple[Any, Any, Any],
        params: Optional[Mapping[str, float]],
    ) -> Dict[str, np.ndarray]:
        """:meth:`eval` of a block plant: every input a vector, the jets per output."""
        sizes = dict(self._native.sizes)
        m, levels, jet = sizes["inputs"], sizes["levels"], sizes["jet"]
        lo, hi, delta = bounds
        constrained = _mode(mode)
        if constrained and any(v is None for v in bounds):
            raise Error("mode 'constrained' needs lo, hi and delta")
        if not constrained and any(v is not None for v in bounds):
            raise Error("lo, hi and delta are the constrained law's; pass mode='constrained'")

        def per_input(name: str, value: Any) -> np.ndarray:
            array = _floats(name, value)
            return np.broadcast_to(array, (m,)) if array.ndim == 0 else array

        def jets(name: str, value: Any) -> np.ndarray:
            array = _floats(name, value)
            if array.shape[-2:] != (m, jet):
                raise Error(f"`{name}` has shape {array.shape}, but this plant needs (..., {m}, {jet}): a jet per output")
            return array.reshape(array.shape[:-2] + (m * jet,))

        gains = _floats("k", k)
        if gains.shape[-1:] == (m,) and gains.shape[-2:-1] == (levels + 1,):
            gains = gains.reshape(gains.shape[:-2] + ((levels + 1) * m,))
        elif gains.shape[-1:] == (levels + 1,):
            gains = np.repeat(gains, m, axis=-1)
        else:
            raise Error(f"`k` has shape {gains.shape}, but this plant needs (..., {levels + 1}, {m}) or (..., {levels + 1})")
        arrays = {"x": _floats("x", x), "u": per_input("u", u), "yd": jets("yd", yd), "k": gains}
        for name, value in zip(("p1", "p2", "u_min", "u_max"), actuator):
            arrays[name] = per_input(name, value)
        if constrained:
            arrays.update(lo=jets("lo", lo), hi=jets("hi", hi), delta=per_input("delta", delta))
        widths = {"x": sizes["states"], "u": m, "yd": m * jet, "k": sizes["gains"], "lo": m * jet, "hi": m * jet}
        widths.update({name: m for name in ("p1", "p2", "u_min", "u_max", "delta")})
        for name, array in arrays.items():
            if array.ndim == 0 or array.shape[-1] != widths[name]:
                raise Error(f"`{name}` has shape {array.shape}, but this plant needs (..., {widths[name]})")
        batches = {name: array.shape[:-1] for name, array in arrays.items()}
        return self._run_batch(mode, arrays, widths, batches, params, scalar=("v", "v_dot"))

    def _run_batch(
        self,
        mode: str,
        arrays: Dict[str, np.ndarray],
        widths: Dict[str, int],
        batches: Dict[str, Tuple[int, ...]],
        params: Optional[Mapping[str, float]],
        *,
        scalar: Tuple[str, ...],
    ) -> Dict[str, np.ndarray]:
        """The batch of checked arrays through the native evaluator: each input as one row
        when every point shares it, else a row per point broadcast to the batch; the values
        by signal, those in ``scalar`` one per point, the rest a vector per point."""
        batch = _broadcast(batches)
        points = int(np.prod(batch, dtype=np.int64))
        inputs: List[np.ndarray] = []
        shared: List[bool] = []
        order = ["x", "u", "yd", "k", "p1", "p2", "u_min", "u_max", "lo", "hi", "delta"]
        for name in order + ["theta_hat", "adaptation"]:
            if name not in arrays:
                inputs.append(np.empty(0, dtype=np.float64))
                shared.append(True)
                continue
            row: Tuple[int, ...] = (widths[name],) if name in widths else ()
            # An input with one value for every point (its batch dimensions all 1, or none)
            # goes once, as its row; the rest, one row per point, broadcast to the batch.
            once = int(np.prod(batches[name], dtype=np.int64)) == 1
            array = arrays[name].reshape(row) if once else arrays[name]
            inputs.append(_flat(array, row if once else batch + row))
            shared.append(once)
        try:
            flat, columns = self._native.eval_batch(mode, points, inputs, shared, self._parameters(params))
        except DomainError as error:
            raise _located(error, batch) from None
        rows = flat.reshape(batch + (dict(self._native.sizes)["row"],))
        out: Dict[str, np.ndarray] = {}
        for name, first, count in columns:
            out[name] = rows[..., first] if name in scalar else rows[..., first : first + count]
        return out

    def _parameters(self, overrides: Optional[Mapping[str, float]]) -> List[float]:
        values = self.params
        for name, value in (overrides or {}).items():
            if name not in values:
                known = ", ".join(values) or "none"
                raise Error(f"params: `{name}` is not a parameter of {self.name} (its parameters: {known})")
            values[name] = float(value)
        unset = [name for name, value in values.items() if value is None]
        if unset:
            raise Error(f"params: give a value for {', '.join(unset)} (the spec has none)")
        return [float(v) for v in values.values() if v is not None]

    @property
    def unknowns(self) -> List[str]:
        """The parameters the adaptive laws estimate (the spec's ``unknown``), in the order
        of ``theta_hat``; empty for a spec whose laws know their plant."""
        return list(self._native.unknowns)

    def __repr__(self) -> str:
        return f"<backstep.Design {self.name}: order {self.order}, states {self.states}>"


def _mode(mode: str) -> bool:
    """Whether ``mode`` names the constrained (barrier) law, by the library's one rule."""
    return _native.law_name(mode) == "constrained"


def _floats(name: str, value: Any) -> np.ndarray:
    """An input as a float64 array; a value that is not real numbers is refused by name."""
    array = np.asarray(value)
    if array.dtype.kind not in "biuf":
        raise Error(f"`{name}` holds {array.dtype} values; give real numbers (float64)")
    return array.astype(np.float64, copy=False)


def _flat(array: np.ndarray, shape: Tuple[int, ...]) -> np.ndarray:
    """The array broadcast to ``shape``, C-contiguous and flat, as the native layer reads it."""
    return np.ascontiguousarray(np.broadcast_to(array, shape), dtype=np.float64).reshape(-1)


def _broadcast(batches: Mapping[str, Tuple[int, ...]]) -> Tuple[int, ...]:
    """The batch shape every input's batch dimensions broadcast to; where one does not, a
    :class:`backstep.Error` naming that input, its shape and the shape of those before it."""
    batch: Tuple[int, ...] = ()
    before: List[str] = []
    for name, shape in batches.items():
        try:
            batch = np.broadcast_shapes(batch, shape)
        except ValueError:
            so_far = ", ".join(f"`{b}`" for b in before)
            raise Error(
                f"the batch dimensions do not broadcast: `{name}` has batch shape {shape}, "
                f"which does not broadcast with {batch} (of {so_far})"
            ) from None
        before.append(name)
    return batch


def _located(error: DomainError, batch: Tuple[int, ...]) -> DomainError:
    """The error with each point's flat index as its index in the batch's shape."""
    points = []
    for flat, reason in getattr(error, "points", []):
        index = tuple(int(i) for i in np.unravel_index(flat, batch)) if batch else ()
        points.append((index[0] if len(index) == 1 else index, reason))
    total = int(np.prod(batch, dtype=np.int64))
    message = _native.domain_message([(str(index), reason) for index, reason in points], total)
    located = DomainError(message)
    located.points = points
    return located


def _toml(table: Mapping[str, Any]) -> str:
    """A spec's TOML text from a table of strings, numbers, lists of strings and tables."""

    def value(v: Any) -> str:
        if isinstance(v, bool):
            raise Error(f"{v!r} is not a number or a string")
        if isinstance(v, str):
            return _toml_string(v)
        if isinstance(v, (int, float, np.integer, np.floating)):
            f = float(v)
            if isinstance(v, (int, np.integer)):
                return str(int(v))
            return repr(f) if np.isfinite(f) else ("nan" if f != f else ("inf" if f > 0 else "-inf"))
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(item) for item in v) + "]"
        raise Error(f"{v!r} is not a number, a string or a list")

    lines = []
    tables = []
    for key, v in table.items():
        if isinstance(v, Mapping):
            tables.append((key, v))
        else:
            lines.append(f"{key} = {value(v)}")
    for key, entries in tables:
        lines.append(f"\n[{key}]")
        for name, v in entries.items():
            lines.append(f"{_toml_string(str(name))} = {value(v)}")
    return "\n".join(lines) + "\n"


def _toml_string(text: str) -> str:
    escaped = text.replace("\\", "\\\\").replace('"', '\\"')
    escaped = "".join(c if c >= " " or c == "\t" else f"\\u{ord(c):04x}" for c in escaped)
    return f'"{escaped}"'


class Scenario:
    """A scenario: a spec, its gains, actuator, reference, bounds, initial states and run
    settings, validated and designed. Make one with :meth:`from_file` or :meth:`from_toml`.
    """

    __slots__ = ("_native",)

    def __init__(self, native: Union[_native.NativeScenario, _native.NativeBlockScenario]) -> None:
        self._native = native

    @classmethod
    def from_file(cls, path: PathLike) -> "Scenario":
        """Reads, validates and designs the scenario file at ``path``."""
        return cls(_native.scenario_from_file(os.fspath(path)))

    @classmethod
    def from_toml(cls, text: str, path: PathLike = "scenario.toml") -> "Scenario":
        """Validates and designs a scenario from its text. ``path`` names it in messages
        and anchors its relative ``spec`` path (default: the working directory)."""
        return cls(_native.scenario_from_toml(text, os.fspath(path)))

    def with_values(self, values: Mapping[str, float]) -> "Scenario":
        """The scenario with knobs set by their ``[explore.vary]`` names (``k1``, ``p1``,
        ``p2``, ``ts``, ``xi``, ``delta``, ``params.<name>``; a block plant's also per
        channel, ``k2.q1``, ``p1.tau2``, ``xi.tau1``, ``delta.q1``), checked by the file's
        own rules; the simulated plant's parameters follow the design's unless ``[truth]``
        sets them."""
        return Scenario(self._native.with_values([(str(k), float(v)) for k, v in values.items()]))

    def with_semantics(self, semantics: str) -> "Scenario":
        """The scenario run in ``"continuous"`` or ``"sampled"`` time."""
        return Scenario(self._native.with_semantics(semantics))

    @property
    def is_block(self) -> bool:
        """Whether its plant has several inputs (a block plant, docs/mimo.md)."""
        return isinstance(self._native, _native.NativeBlockScenario)

    @property
    def inputs(self) -> List[str]:
        """The inputs' names (a block plant's; one input's name otherwise)."""
        if isinstance(self._native, _native.NativeBlockScenario):
            return list(self._native.inputs)
        return [self.design().input]

    @property
    def outputs(self) -> List[str]:
        """The outputs' names: a block plant's first level, or the one output."""
        if isinstance(self._native, _native.NativeBlockScenario):
            return list(self._native.outputs)
        return [self.states[0]]

    def _single(self, what: str) -> _native.NativeScenario:
        """The single-input scenario, for what takes only one; a block scenario is refused."""
        if isinstance(self._native, _native.NativeBlockScenario):
            raise ScenarioError(
                f"{self.path}: its spec is a block plant (several inputs): {what} takes "
                "single-input plants today; backstep.simulate, explore and tune take it"
            )
        return self._native

    @property
    def name(self) -> str:
        """The file's stem, which names it in summaries."""
        return self._native.name

    @property
    def path(self) -> Path:
        return Path(self._native.path)

    @property
    def spec_path(self) -> Path:
        return Path(self._native.spec_path)

    @property
    def text(self) -> str:
        """The scenario's TOML text as read."""
        return self._native.text

    @property
    def order(self) -> int:
        return self._native.order

    @property
    def states(self) -> List[str]:
        """The state names, the output first."""
        return list(self._native.states)

    @property
    def law(self) -> str:
        """``"tracking"``, or ``"constrained"`` for a scenario with output bounds."""
        return self._native.law

    @property
    def semantics(self) -> str:
        return self._native.semantics

    @property
    def knobs(self) -> Dict[str, float]:
        """Every knob :meth:`with_values` takes, with its value here."""
        return dict(self._native.knobs)

    @property
    def initial_states(self) -> Dict[str, List[float]]:
        return {name: list(x0) for name, x0 in self._native.initial_states}

    def design(self) -> Design:
        """The design of the scenario's spec."""
        return Design.from_file(self.spec_path)

    def __reduce__(self) -> Tuple[Any, Tuple[str, str]]:
        # Pickled as its text and path (for Dask's workers): it is read again where it
        # lands, so the spec file must be at the same path there.
        return (_scenario_from_state, (self.text, os.fspath(self.path)))

    def __repr__(self) -> str:
        return f"<backstep.Scenario {self.name}: {self.law} law, {len(self.initial_states)} runs>"


def _scenario_from_state(text: str, path: str) -> Scenario:
    return Scenario.from_toml(text, path)


class Run:
    """One run of a simulation: its name, initial state, summary, events and trace."""

    __slots__ = ("name", "x0", "summary", "events", "trace", "arrays")

    def __init__(
        self,
        name: str,
        x0: List[float],
        summary: Dict[str, Any],
        trace: Dict[str, np.ndarray],
        arrays: Dict[str, np.ndarray],
    ):
        self.name = name
        self.x0 = x0
        #: The run's entry of summary.json.
        self.summary = summary
        #: The run's events (``t``, ``kind``, ``message``), as summary.json lists them.
        self.events: List[Dict[str, Any]] = list(summary.get("events", []))
        #: The CSV's columns by name (and, for a single-input plant, ``x`` ``(T, n)``, ``y_d``
        #: and ``u_c``).
        self.trace = trace
        #: The trace as arrays: ``x`` ``(T, n)``, and ``y_d``, ``u``, ``u_c`` ``(T, m)``, one
        #: column per output or input (m = 1 for a single-input plant).
        self.arrays = arrays

    def __repr__(self) -> str:
        return f"<backstep.Run {self.name}: {len(self.trace['t'])} samples, {len(self.events)} events>"


class Simulation:
    """Every run of a scenario, as ``backstep simulate`` makes them."""

    __slots__ = ("summary", "runs", "states")

    def __init__(self, summary: Dict[str, Any], runs: List[Run], states: List[str]):
        #: summary.json's contents.
        self.summary = summary
        self.runs = runs
        self.states = states

    @property
    def law(self) -> str:
        """``"tracking"`` or ``"constrained"``."""
        return str(self.summary["law"])

    @property
    def semantics(self) -> str:
        """``"continuous"`` or ``"sampled"``."""
        return str(self.summary["semantics"])

    def run(self, name: str) -> Run:
        """The run named ``name``."""
        for run in self.runs:
            if run.name == name:
                return run
        raise KeyError(f"no run named {name!r}; the runs are {[r.name for r in self.runs]}")

    def to_pandas(self) -> Any:
        """One long DataFrame: a ``run`` column, then the CSV's columns (needs pandas,
        ``pip install ./python[pandas]``)."""
        try:
            import pandas as pd  # type: ignore[import-untyped, unused-ignore]
        except ImportError:
            raise ImportError("Simulation.to_pandas needs pandas: pip install pandas") from None
        frames = []
        for run in self.runs:
            columns: Dict[str, Any] = {"run": run.name}
            columns.update({k: v for k, v in run.trace.items() if np.ndim(v) == 1 and k not in ("y_d", "u_c")})
            frames.append(pd.DataFrame(columns))
        return pd.concat(frames, ignore_index=True)

    def __repr__(self) -> str:
        return f"<backstep.Simulation {self.summary['scenario']}: {self.law}, {len(self.runs)} runs>"


def simulate(scenario: Scenario, semantics: Optional[str] = None, *, progress: bool = False) -> Simulation:
    """Runs every initial state of ``scenario`` in closed loop, as ``backstep simulate``
    does; ``semantics`` overrides its ``[run]`` semantics. Ctrl-C stops it."""
    if semantics is not None:
        scenario = scenario.with_semantics(semantics)
    summary, runs = scenario._native.simulate(progress)
    states = scenario.states
    made = []
    for (name, x0, columns), entry in zip(runs, summary["runs"]):
        trace = {column: values for column, values in columns}
        arrays = {"x": np.stack([trace[s] for s in states], axis=-1)}
        if scenario.is_block:
            # The CSV's columns alone in the trace (a state may be named `x` or `u`), the
            # (T, m) arrays beside them.
            for key, prefix, names in (
                ("y_d", "yd.", scenario.outputs),
                ("u", "u.", scenario.inputs),
                ("u_c", "uc.", scenario.inputs),
            ):
                arrays[key] = np.stack([trace[f"{prefix}{n}"] for n in names], axis=-1)
        else:
            arrays.update(y_d=trace["yd"][:, None], u=trace["u"][:, None], u_c=trace["uc"][:, None])
            trace["x"] = arrays["x"]
            trace["y_d"] = trace["yd"]
            trace["u_c"] = trace["uc"]
        made.append(Run(name, list(x0), entry, trace, arrays))
    return Simulation(summary, made, states)


def certify(
    scenario: Scenario,
    out: Optional[PathLike] = None,
    *,
    plane: Optional[str] = None,
    progress: bool = False,
) -> Dict[str, Any]:
    """Certifies the scenario's law over its ``[certify]`` box, as ``backstep certify``
    does, and returns the certificate as a dict with ``certificate.json``'s keys: ``status``,
    ``uc_bound``, ``counterexample``, ``undecided`` (where boxes stayed undecided: their
    ``hull``, ``volume`` and ``uc_abs_max_seen``; ``None`` where none did), … and
    ``invariant`` (its ``level``, ``status`` and, for each initial state, ``v0`` and
    ``inside``). With ``out``, writes that directory's files
    too (``certificate.json``, ``boxes.svg``, ``invariant.svg``, drawn in the plane
    ``plane``, as "x1,x2"). A scenario without ``[certify]`` raises :class:`ScenarioError`;
    Ctrl-C stops it."""
    return scenario._single("certify").certify(None if out is None else os.fspath(out), plane, progress)


def export_fmu(
    scenario: Scenario,
    path: PathLike,
    fmi: int = 2,
    plant: bool = False,
    *,
    sources_only: bool = False,
) -> List[str]:
    """Writes ``scenario``'s sampled controller as an FMI 2.0 (``fmi=2``) or 3.0 (``fmi=3``)
    co-simulation FMU at ``path``, as ``backstep fmu`` does; with ``plant=True``, its plant
    at ``[truth]`` with its actuator instead, the controller's partner in a loop of two FMUs.
    The FMU holds its C sources and, unless ``sources_only``, this platform's binary (built
    with the C compiler on the path, or ``$CC``). Returns the archive's file names. The file
    is written whole or not at all; a refused export raises :class:`ScenarioError` (or
    ``OSError`` for the file itself). See docs/fmu.md for the variables and their meaning."""
    return scenario._single("export_fmu").export_fmu(os.fspath(path), fmi, plant, sources_only)


Rows = List[Dict[str, Any]]


def explore(
    scenario: Scenario,
    jobs: Optional[int] = None,
    shard: Optional[Tuple[int, int]] = None,
    out: Optional[PathLike] = None,
    *,
    resume: bool = False,
    progress: bool = False,
) -> Rows:
    """Sweeps the scenario's ``[explore]`` table: one row per candidate (of shard
    ``(k, n)``: the candidates whose index is k mod n), the rows ``backstep explore`` writes
    to results.jsonl, bit for bit. With ``out``, it writes the same files there too (and
    ``resume`` continues a sweep in it). ``jobs`` is the most worker threads (default: one
    per core). Ctrl-C stops it between candidates with ``KeyboardInterrupt``."""
    return scenario._native.explore(jobs, shard, None if out is None else os.fspath(out), resume, progress)


def tune(scenario: Scenario, budget: int, out: Optional[PathLike] = None, *, progress: bool = False) -> Rows:
    """Tunes the design with Nelder–Mead over the ``[explore]`` table's knobs, objective and
    constraints, from the file's own values, as ``backstep tune`` does: the rows of every
    evaluation; with ``out``, the files ``backstep tune`` writes."""
    if isinstance(budget, bool) or not isinstance(budget, (int, np.integer)) or budget < 0:
        raise Error(f"budget {budget!r}: give a whole number of evaluations")
    return scenario._native.tune(int(budget), None if out is None else os.fspath(out), progress)


def merge(
    parts: Iterable[Union[PathLike, Rows]],
    *,
    out: Optional[PathLike] = None,
    allow_partial: bool = False,
    scenario: Optional[Scenario] = None,
) -> Rows:
    """Joins the shards of a sweep into the rows of the unsharded sweep, by index.

    ``parts`` are either the shards' output directories (merged as ``backstep explore
    merge`` does, checked to be one sweep, every shard whole unless ``allow_partial``, and
    written to ``out`` when given), or the row lists :func:`explore` returned (then, with
    ``scenario``, checked to hold every candidate unless ``allow_partial``). A candidate
    that two parts hold differently is refused.
    """
    given: List[Union[PathLike, Rows]] = list(parts)
    if not given:
        raise Error("merge needs at least one part: shard directories or row lists")
    dirs = [os.fspath(p) for p in given if isinstance(p, (str, os.PathLike))]
    lists = [p for p in given if not isinstance(p, (str, os.PathLike))]
    if dirs and lists:
        raise Error("merge takes directories or row lists, not both")
    if dirs:
        return _native.merge_dirs(dirs, None if out is None else os.fspath(out), allow_partial)
    if out is not None:
        raise Error("out is for merging directories; row lists are merged in memory")
    rows: Dict[int, Dict[str, Any]] = {}
    for part in lists:
        for row in part:
            index = int(row["index"])
            if index in rows and rows[index] != row:
                raise Error(f"candidate {index} differs between parts")
            rows[index] = row
    if scenario is not None and not allow_partial:
        count = scenario._native.candidate_count()
        missing = [i for i in range(count) if i not in rows]
        if missing:
            shown = ", ".join(str(i) for i in missing[:10])
            raise Error(
                f"the parts hold {len(rows)} of {count} candidates (missing {shown}"
                f"{', …' if len(missing) > 10 else ''}); give every shard, or pass allow_partial=True"
            )
    return [rows[i] for i in sorted(rows)]
