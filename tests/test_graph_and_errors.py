"""The one graph utility module, and library errors that name Python arguments.

:mod:`femnet.frame.graph` computes components, representatives and segment
contraction for every user; the library words its errors with its own
argument names (:func:`femnet.errors.arg`), and the command line words them
with its flag tables.
"""

import numpy as np
import pytest

from femnet.errors import FemnetError, arg, argument_namer
from femnet.frame.graph import component_labels, contract_segments, merged_nodes, representatives


def test_components_and_representatives():
    # 0-1-2 and 4-5 joined, 3 and 6 alone
    a, b = np.array([1, 2, 5]), np.array([0, 1, 4])
    lab = component_labels(7, a, b)
    assert len(set(lab)) == 4 and lab[0] == lab[1] == lab[2] and lab[4] == lab[5]
    first = representatives(lab)
    assert sorted(first) == [0, 3, 4, 6]
    assert np.array_equal(first[lab], [0, 0, 0, 3, 4, 4, 6])
    assert np.array_equal(merged_nodes(7, a, b), [0, 0, 0, 3, 4, 4, 6])
    assert np.array_equal(merged_nodes(3, a[:0], b[:0]), [0, 1, 2])       # no edges
    assert representatives(np.zeros(0, int)).shape == (0,)
    # any map onto merged nodes: the smallest original node of each
    assert np.array_equal(representatives([2, 0, 1, 0, 2]), [1, 2, 0])


def test_contract_segments():
    seg = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [1, 3]])
    short = np.array([True, False, False, False, True])       # 0-1 and 1-3: nodes 0, 1, 3 merge
    rep, merged, kept = contract_segments(4, seg, short)
    assert np.array_equal(rep, [0, 0, 2, 0])
    assert np.array_equal(merged, [[0, 0], [0, 2], [2, 0], [0, 0], [0, 0]])
    # 3-0 collapsed with the short ones; 1-2 and 2-3 remain
    assert np.array_equal(kept, [False, True, True, False, False])


def test_argument_namer():
    name = argument_namer()
    assert str(FemnetError(name("steps"))) == "steps"
    name = argument_namer({"steps": "--steps"})
    assert (name("steps"), str(FemnetError(name("spacing")))) == ("--steps", "spacing")


def test_errors_carry_their_arguments_and_are_worded_by_a_table():
    """A message names its arguments (errors.arg): printed, the Python names;
    worded with a command's table, its flags (femnet.cli.main, one table per command)."""
    e = FemnetError(f"{arg('min_length')} 0.1 contracts fibre 3; try {arg('min_length')} {arg('x')}")
    assert str(e) == "min_length 0.1 contracts fibre 3; try min_length x"
    assert e.arguments == ("min_length", "min_length", "x")
    assert e.worded({"min_length": "--min-segment"}) == \
        "--min-segment 0.1 contracts fibre 3; try --min-segment x"
    wrapped = e.prefixed("f.csv: ")
    assert type(wrapped) is FemnetError and wrapped.worded({"x": "--x"}).endswith("min_length --x")


def test_strain_steps_speaks_python_and_the_flags_it_is_given():
    from femnet.nonlinear.shear import strain_steps
    flags = {"strain_max": "--strain-max", "steps": "--steps", "spacing": "--spacing",
             "log_from": "--log-from"}
    for args, py, cli in [((0.1, 0), "steps must be >= 1", "--steps must be >= 1"),
                          ((-1.0, 3), "strain_max must be", "--strain-max must be"),
                          ((0.1, 3, "linear", 0.01), "log_from needs spacing log",
                           "--log-from needs --spacing log"),
                          ((0.1, 3, "cubic"), "spacing must be linear or log",
                           "--spacing must be linear or log"),
                          ((0.1, 3, "log", 0.5), "log_from must lie between 0 and strain_max",
                           "--log-from must lie between 0 and --strain-max")]:
        with pytest.raises(FemnetError) as e:
            strain_steps(*args)
        assert str(e.value).startswith(py) and "--" not in str(e.value), str(e.value)
        assert e.value.worded(flags).startswith(cli)


def test_library_errors_name_python_arguments():
    from femnet.runs.runner import make_executor
    from femnet.greens.runner import make_greens_params
    from femnet.plot.view import check_picture_name
    from femnet.problem.fibres import problem_from_fibres
    with pytest.raises(FemnetError, match="^n_sources must be >= 1"):
        make_greens_params(20.0, 3.0, 0, 1, lam=0.191)
    with pytest.raises(FemnetError, match="^workers must be >= 1"):
        make_executor(-1, None)
    with pytest.raises(FemnetError, match="^screenshot x.txt: expected a picture") as e:
        check_picture_name("x.txt")
    assert e.value.worded({"screenshot": "--screenshot"}).startswith("--screenshot x.txt")
    lone = [np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([[0.0, 1.0], [1.0, 1.0]])]   # no crossing
    with pytest.raises(FemnetError, match=r"\(keep_ends keeps every fibre\)") as e:
        problem_from_fibres(lone, kappa=1e-3)
    assert "(--keep-ends keeps every fibre)" in e.value.worded({"keep_ends": "--keep-ends"})
    with pytest.raises(FemnetError, match="^kappa: expected positive"):
        problem_from_fibres(lone, kappa=-1.0)


def test_contract_names_min_length():
    from femnet.problem.contract import contract
    from femnet.problem.fibres import problem_from_fibres
    # two close vertical fibres and two horizontal ones across them: each horizontal
    # fibre is one 0.01 segment between its crosslinks, which contraction removes
    fibres = [np.array([[0.0, 0.0], [0.0, 4.0]]), np.array([[0.01, 0.0], [0.01, 4.0]]),
              np.array([[-1.0, 2.0], [1.0, 2.0]]), np.array([[-1.0, 3.0], [1.0, 3.0]])]
    prob = problem_from_fibres(fibres, kappa=1e-3)
    short = prob.segment_lengths().min()
    with pytest.raises(FemnetError, match="^min_length .* contracts fibre") as e:
        contract(prob, 2 * short)
    assert e.value.worded({"min_length": "--min-segment"}).startswith("--min-segment")
