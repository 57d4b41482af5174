"""`Design.eval`: broadcasting, shapes, dtypes, memory layouts, and bad points refused whole,
every one named."""

from __future__ import annotations

import numpy as np
import pytest

import backstep

from conftest import REPO

ACTUATOR = dict(p1=100.0, p2=0.1, u_min=-0.5, u_max=0.75)


@pytest.fixture(scope="module")
def paper():
    return backstep.Design.from_file(REPO / "specs/paper.toml")


def one_point(design, x, u=0.1, yd=(0.2, 0.3, 0.0, -0.3), k=(2.0, 2.0, 2.0), **kw):
    """The oracle of broadcasting: each point evaluated alone, as a batch of one."""
    args = dict(ACTUATOR)
    args.update(kw)
    return design.eval(np.array(x), u, np.array(yd), np.array(k), **args)


def test_a_single_point_has_scalar_shapes(paper):
    values = one_point(paper, [0.1, -0.2])
    assert values["phi"].shape == (2,) and values["u_c"].shape == ()
    assert all(v.dtype == np.float64 for v in values.values())


def test_batch_dimensions_broadcast_and_agree_with_each_point_alone(paper):
    rng = np.random.default_rng(7)
    x = rng.uniform(-0.4, 0.4, size=(3, 1, 2))      # (3, 1) points
    u = rng.uniform(-0.3, 0.5, size=(4,))             # (4,)
    k = np.array([2.0, 3.0, 1.5])                      # shared
    yd = np.array([0.2, 0.3, 0.0, -0.3])
    p1 = np.array([[50.0], [100.0], [150.0]])          # (3, 1)
    values = paper.eval(x, u, yd, k, p1=p1, p2=0.1, u_min=-0.5, u_max=0.75)
    assert values["phi"].shape == (3, 4, 2) and values["u_c"].shape == (3, 4)
    for i in range(3):
        for j in range(4):
            alone = one_point(paper, x[i, 0], u=u[j], k=k, p1=p1[i, 0])
            for name in values:
                assert np.array_equal(values[name][i, j], alone[name]), (name, i, j)


def test_shapes_that_do_not_fit_are_refused_with_the_shape_expected(paper):
    with pytest.raises(backstep.Error, match=r"`x` has shape \(5, 3\).*needs \(\.\.\., 2\)"):
        paper.eval(np.zeros((5, 3)), 0.0, np.zeros(4), np.full(3, 2.0), **ACTUATOR)
    with pytest.raises(backstep.Error, match=r"`k` has shape \(2,\).*needs \(\.\.\., 3\)"):
        paper.eval(np.zeros(2), 0.0, np.zeros(4), np.full(2, 2.0), **ACTUATOR)
    with pytest.raises(backstep.Error, match="do not broadcast"):
        paper.eval(np.zeros((5, 2)), np.zeros(3), np.zeros(4), np.full(3, 2.0), **ACTUATOR)


def test_a_shape_that_does_not_broadcast_names_the_argument_and_both_shapes(paper):
    with pytest.raises(backstep.Error, match=r"`u` has batch shape \(3,\), which does not broadcast with \(5,\) \(of `x`"):
        paper.eval(np.zeros((5, 2)), np.zeros(3), np.zeros(4), np.full(3, 2.0), **ACTUATOR)
    with pytest.raises(backstep.Error, match=r"`p1` has batch shape \(2, 3\), which does not broadcast with \(4, 1\)"):
        paper.eval(np.zeros((4, 1, 2)), 0.0, np.zeros(4), np.full(3, 2.0), p1=np.full((2, 3), 100.0),
                   p2=0.1, u_min=-0.5, u_max=0.75)


@pytest.mark.parametrize("shape", [(2,), (1, 2), (1, 1, 2)])
def test_a_batch_of_one_point_in_any_shape_is_that_point(paper, shape):
    x = np.array([0.1, -0.2]).reshape(shape)
    values = paper.eval(x, 0.1, np.array([0.2, 0.3, 0.0, -0.3]), np.array([2.0, 2.0, 2.0]), **ACTUATOR)
    alone = one_point(paper, [0.1, -0.2])
    batch = shape[:-1]
    for name, value in values.items():
        vector = name in ("phi", "eta", "eta_dot")
        assert value.shape == batch + ((2,) if vector else ()), (name, value.shape)
        assert np.array_equal(value.reshape(alone[name].shape), alone[name]), name


def test_inputs_of_one_point_in_a_batch_shape_are_shared_by_every_point(paper):
    rng = np.random.default_rng(3)
    x = rng.uniform(-0.4, 0.4, size=(2, 3, 2))
    # The gains, the reference and u as (1, 1, ...) arrays: one value for every point.
    k = np.array([2.0, 3.0, 1.5]).reshape(1, 1, 3)
    yd = np.array([0.2, 0.3, 0.0, -0.3]).reshape(1, 1, 4)
    u = np.full((1, 1), 0.05)
    values = paper.eval(x, u, yd, k, **ACTUATOR)
    assert values["u_c"].shape == (2, 3)
    for i in range(2):
        for j in range(3):
            alone = one_point(paper, x[i, j], u=0.05, k=k.reshape(3))
            assert values["u_c"][i, j] == alone["u_c"]


def test_higher_rank_batches_broadcast_every_input(paper):
    rng = np.random.default_rng(5)
    x = rng.uniform(-0.4, 0.4, size=(2, 1, 3, 2))       # (2, 1, 3)
    u = rng.uniform(-0.3, 0.5, size=(4, 1))             # (4, 1)
    p2 = np.array([0.05, 0.1, 0.2])                      # (3,)
    values = paper.eval(x, u, np.array([0.2, 0.3, 0.0, -0.3]), np.array([2.0, 2.0, 2.0]),
                        p1=100.0, p2=p2, u_min=-0.5, u_max=0.75)
    assert values["eta"].shape == (2, 4, 3, 2) and values["v"].shape == (2, 4, 3)
    for a in range(2):
        for b in range(4):
            for c in range(3):
                alone = one_point(paper, x[a, 0, c], u=u[b, 0], p2=p2[c])
                assert np.array_equal(values["eta"][a, b, c], alone["eta"])


def test_integer_and_float32_inputs_are_cast_and_strings_refused(paper):
    want = paper.eval(np.zeros((2, 2)), 0.0, np.zeros(4), np.full(3, 2.0), **ACTUATOR)
    ints = paper.eval(np.zeros((2, 2), dtype=np.int32), 0, np.zeros(4, dtype=np.int64),
                      np.full(3, 2, dtype=np.int16), **ACTUATOR)
    singles = paper.eval(np.zeros((2, 2), dtype=np.float32), np.float32(0.0), np.zeros(4, dtype=np.float32),
                         np.full(3, 2.0, dtype=np.float32), **ACTUATOR)
    for name in want:
        assert np.array_equal(want[name], ints[name]) and np.array_equal(want[name], singles[name])
    with pytest.raises(backstep.Error, match="`x` holds <U"):
        paper.eval(np.array([["a", "b"]]), 0.0, np.zeros(4), np.full(3, 2.0), **ACTUATOR)
    with pytest.raises(backstep.Error, match="`u` holds complex128"):
        paper.eval(np.zeros(2), 1j, np.zeros(4), np.full(3, 2.0), **ACTUATOR)
    with pytest.raises(backstep.Error, match="`k` holds object"):
        paper.eval(np.zeros(2), 0.0, np.zeros(4), np.array([2.0, None, 2.0], dtype=object), **ACTUATOR)


def test_non_contiguous_and_fortran_arrays_give_the_same_values(paper):
    rng = np.random.default_rng(3)
    base = rng.uniform(-0.4, 0.4, size=(6, 4))
    strided = base[::2, 1::2]                       # (3, 2), neither C nor F contiguous
    fortran = np.asfortranarray(strided)
    copy = np.ascontiguousarray(strided)
    assert not strided.flags.c_contiguous
    args = (0.1, np.zeros(4), np.full(3, 2.0))
    a = paper.eval(strided, *args, **ACTUATOR)
    b = paper.eval(fortran, *args, **ACTUATOR)
    c = paper.eval(copy, *args, **ACTUATOR)
    for name in a:
        assert np.array_equal(a[name], c[name]) and np.array_equal(b[name], c[name])
    assert np.array_equal(strided, copy), "the inputs are not modified"


def test_bad_points_are_each_named_and_nothing_is_returned(paper):
    x = np.zeros((2, 3, 2))
    x[0, 1, 0] = np.nan
    u = np.zeros((2, 3))
    u[1, 2] = 0.9                                   # above u_max
    k = np.full((2, 3, 3), 2.0)
    k[1, 0, 1] = -1.0                               # gains must be positive
    with pytest.raises(backstep.DomainError) as caught:
        paper.eval(x, u, np.zeros(4), k, **ACTUATOR)
    error = caught.value
    assert [index for index, _ in error.points] == [(0, 1), (1, 0), (1, 2)]
    reasons = dict(error.points)
    assert "NaN" in reasons[(0, 1)]
    assert "gain" in reasons[(1, 0)]
    assert "u" in reasons[(1, 2)]
    assert "3 of 6 points" in str(error)
    assert isinstance(error, backstep.Error) and isinstance(error, ValueError)


def test_a_one_dimensional_batch_names_points_by_integer(paper):
    x = np.zeros((4, 2))
    x[2, 1] = np.inf
    with pytest.raises(backstep.DomainError) as caught:
        paper.eval(x, 0.0, np.zeros(4), np.full(3, 2.0), **ACTUATOR)
    assert [index for index, _ in caught.value.points] == [2]


def test_nan_in_any_input_is_refused_never_returned(paper):
    good = dict(x=np.zeros(2), u=0.0, yd=np.zeros(4), k=np.full(3, 2.0), **ACTUATOR)
    for name in ["x", "u", "yd", "k", "p1", "p2", "u_min", "u_max"]:
        args = dict(good)
        value = np.array(args[name], dtype=float)
        value.flat[0] = np.nan
        args[name] = value
        with pytest.raises(backstep.DomainError):
            paper.eval(args.pop("x"), args.pop("u"), args.pop("yd"), args.pop("k"), **args)


def test_the_constrained_law_needs_its_bounds_and_checks_them(paper):
    args = (np.zeros(2), 0.0, np.zeros(4), np.full(3, 2.0))
    with pytest.raises(backstep.Error, match="needs lo, hi, delta"):
        paper.eval(*args, mode="constrained", **ACTUATOR)
    with pytest.raises(backstep.Error, match="mode='constrained'"):
        paper.eval(*args, lo=np.full(4, -1.0), **ACTUATOR)
    lo, hi = np.array([-1.0, 0, 0, 0]), np.array([1.0, 0, 0, 0])
    values = paper.eval(*args, mode="constrained", lo=lo, hi=hi, delta=1.0, **ACTUATOR)
    assert np.isfinite(values["u_c"])
    with pytest.raises(backstep.DomainError, match="y_lo < y < y_hi"):
        paper.eval(np.array([1.5, 0.0]), *args[1:], mode="constrained", lo=lo, hi=hi, delta=1.0, **ACTUATOR)
    with pytest.raises(backstep.Error, match="mode `sideways`"):
        paper.eval(*args, mode="sideways", **ACTUATOR)


def test_params_override_the_specs_values(paper):
    args = (np.array([0.3, 0.1]), 0.1, np.zeros(4), np.full(3, 2.0))
    default = paper.eval(*args, **ACTUATOR)
    same = paper.eval(*args, params={"a": 0.1}, **ACTUATOR)
    other = paper.eval(*args, params={"a": 0.5}, **ACTUATOR)
    assert np.array_equal(default["u_c"], same["u_c"]) and not np.array_equal(default["u_c"], other["u_c"])
    with pytest.raises(backstep.Error, match="`b` is not a parameter"):
        paper.eval(*args, params={"b": 1.0}, **ACTUATOR)
    with pytest.raises(backstep.Error, match="`a` = NaN is not a finite number"):
        paper.eval(*args, params={"a": float("nan")}, **ACTUATOR)


def test_an_empty_batch_gives_empty_arrays(paper):
    values = paper.eval(np.zeros((0, 2)), 0.0, np.zeros(4), np.full(3, 2.0), **ACTUATOR)
    assert values["phi"].shape == (0, 2) and values["u_c"].shape == (0,)
    # Empty in any dimension, with other inputs per point along the others.
    values = paper.eval(np.zeros((3, 0, 2)), np.zeros((3, 1)), np.zeros(4), np.full(3, 2.0), **ACTUATOR)
    assert values["eta_dot"].shape == (3, 0, 2) and values["rho"].shape == (3, 0)


def _block_arrays(point, m):
    """A CasADi fixture point of a block spec as Design.eval's arrays."""
    per = lambda v: np.broadcast_to(np.asarray(v, dtype=float), (m,))
    jets = lambda jets: np.array([[np.nan] * len(point["yd"][0]) if j is None else j for j in jets])
    k = np.array([np.broadcast_to(np.asarray(level, dtype=float), (m,)) for level in point["k"]])
    arrays = dict(
        x=np.array(point["x"]), u=np.array(point["u"]), yd=np.array(point["yd"]), k=k,
        p1=per(point["p1"]), p2=per(point["p2"]), u_min=per(point["umin"]), u_max=per(point["umax"]),
    )
    if point.get("lo") is not None and len(point["lo"]) > 0:
        arrays.update(lo=jets(point["lo"]), hi=jets(point["hi"]), delta=per(point["delta"]))
    return arrays


@pytest.mark.parametrize(
    "stem, spec",
    [("arm2", "arm2"), ("ship3", "ship3"), ("coupled2", "coupled2"), ("arm2_q2_unbounded", "variants/arm2_q2_unbounded")],
)
def test_a_block_design_evaluates_every_casadi_fixture_point_in_one_batch(stem, spec):
    import json

    design = backstep.Design.from_file(REPO / f"specs/block/{spec}.toml")
    assert design.is_block and len(design.inputs) >= 2
    fixture = json.loads((REPO / f"tests/casadi/block/{stem}.json").read_text())
    m = len(design.inputs)
    for mode in ("tracking", "constrained"):
        entries = fixture[f"{mode}_points"]
        points = [_block_arrays(e["point"], m) for e in entries]
        stacked = {name: np.stack([p[name] for p in points]) for name in points[0]}
        values = design.eval(mode=mode, **stacked)
        assert values["u_c"].shape == (len(entries), m) and values["v"].shape == (len(entries),)
        for i, entry in enumerate(entries):
            want = entry[mode]
            for name, key in (("phi", "phi"), ("eta", "eta"), ("eta_dot", "eta_dot"), ("rho", "rho"), ("u_c", "uc"), ("v", "v"), ("v_dot", "v_dot")):
                np.testing.assert_allclose(values[name][i], want[key], rtol=1e-10, atol=1e-10, err_msg=f"{stem} {mode} {i} {name}")


def test_a_block_design_broadcasts_and_refuses_a_singular_input_matrix():
    design = backstep.Design.from_file(REPO / "specs/block/arm2.toml")
    rng = np.random.default_rng(3)
    x = rng.uniform(-0.3, 0.3, size=(5, 4))
    args = dict(u=[19.0, 4.0], yd=np.zeros((2, 4)), k=[2.0, 2.0, 2.0], p1=100.0, p2=0.01, u_min=[-40.0, -15.0], u_max=[40.0, 15.0])
    batch = design.eval(x, **args)
    for i in range(5):
        alone = design.eval(x[i], **args)
        np.testing.assert_array_equal(batch["u_c"][i], alone["u_c"])
    assert batch["u_c"].shape == (5, 2) and batch["phi"].shape == (5, 4)
    with pytest.raises(backstep.Error, match=r"\(\.\.\., 2, 4\)"):
        design.eval(x, **{**args, "yd": np.zeros(4)})
    skew = backstep.Design.from_toml(
        'name = "Skew"\nstates = [["x1", "x2"]]\ninput = ["u1", "u2"]\n[dynamics]\nx1 = "(1.0 + x2) * u1 + u2"\nx2 = "u2"\n'
    )
    with pytest.raises(backstep.DomainError, match="G_1 is singular") as error:
        skew.eval(np.array([[0.1, -1.0], [0.1, -0.5]]), u=0.0, yd=np.zeros((2, 3)), k=[2.0, 2.0], p1=10.0, p2=0.1, u_min=-1.0, u_max=1.0)
    assert [index for index, _ in error.value.points] == [0]
