"""MpcSettings by tracker (issue 24): the QP, NL and LTI groups validate their own fields, the loader
names a group's field by its path, and a key of the former flat layout says where it went."""

import pytest

from wl_drake.control import LtiSettings, MpcSettings, NlSettings, QpSettings
from wl_drake.sim import CycleSettings
from wl_drake.site.loader import ConfigError, load_typed

pytestmark = pytest.mark.unit


@pytest.mark.parametrize(
    "group,field",
    [
        (QpSettings(solver="gurobi"), "solver"),
        (QpSettings(osqp_eps=0.0), "osqp_eps"),
        (NlSettings(solver="knitro"), "solver"),
        (NlSettings(max_iterations=0), "max_iterations"),
        (LtiSettings(linearization="midpoint"), "linearization"),
    ],
)
def test_a_group_names_its_own_field(group, field):
    with pytest.raises(ValueError, match=rf"^{field}: "):
        group.validate()


def test_mpc_settings_validate_checks_the_groups_by_path():
    with pytest.raises(ValueError, match=r"^nl\.max_iterations: "):
        MpcSettings(nl=NlSettings(max_iterations=-1)).validate()
    MpcSettings().validate()


@pytest.mark.parametrize(
    "mpc,path",
    [
        ({"qp": {"solver": "gurobi"}}, "mpc.qp.solver"),
        ({"nl": {"max_iterations": 0}}, "mpc.nl.max_iterations"),
        ({"lti": {"linearization": "x"}}, "mpc.lti.linearization"),
    ],
)
def test_the_loader_names_the_group_field(mpc, path):
    with pytest.raises(ConfigError, match=rf"^s\.yaml: {path}: must be"):
        load_typed(CycleSettings, {"mpc": mpc}, source="s.yaml")


def test_the_groups_load_from_a_settings_document():
    s = load_typed(
        CycleSettings,
        {
            "mpc": {
                "horizon": 12,
                "qp": {"solver": "osqp"},
                "nl": {"solver": "ipopt"},
                "lti": {"linearization": "nominal"},
            }
        },
    )
    assert (s.mpc.horizon, s.mpc.qp.solver, s.mpc.nl.solver, s.mpc.lti.linearization) == (
        12,
        "osqp",
        "ipopt",
        "nominal",
    )
    assert s.mpc.qp.osqp_eps == QpSettings().osqp_eps  # the group's fields not given keep their defaults


@pytest.mark.parametrize(
    "old,new",
    [
        ("solver", "qp.solver"),
        ("clarabel_iterative_refinement", "qp.clarabel_iterative_refinement"),
        ("osqp_eps", "qp.osqp_eps"),
        ("nl_solver", "nl.solver"),
        ("nl_max_iterations", "nl.max_iterations"),
        ("lti_linearization", "lti.linearization"),
    ],
)
def test_a_flat_key_says_where_it_moved(old, new):
    with pytest.raises(ConfigError) as e:
        load_typed(CycleSettings, {"mpc": {old: "osqp"}}, source="s.yaml")
    assert str(e.value) == f"s.yaml: mpc.{old}: moved to mpc.{new}"


def test_an_unknown_key_is_still_unknown():
    with pytest.raises(ConfigError, match=r"mpc\.horizn: unknown field; did you mean 'horizon'"):
        load_typed(CycleSettings, {"mpc": {"horizn": 3}}, source="s.yaml")
