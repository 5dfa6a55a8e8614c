"""The setup base class: required hooks (abc) and the attributes the run and the analysis read."""
import numpy as np
import pytest

from dynfrac.diagnostics.branches import snapshot_split
from dynfrac.diagnostics.tip import crack_mask, locate_tip
from dynfrac.io import config_from_dict
from dynfrac.kernels.common import Boundaries, State
from dynfrac.model import ModelParameters
from dynfrac.setups import Setup, StripSetup, build_setup, setup_class
from dynfrac.setups.base import DampingBands, crack_profile
from dynfrac.setups.centered import CenteredSetup

H = 0.2


class _Complete(Setup):
    """A minimal setup: every required hook, nothing else."""

    name = "test"
    boundaries = Boundaries(left="mirror", right="fixed")

    def default_crack_length(self):
        return 0.25 * self.grid.width

    @property
    def seed_tip_x(self):
        return self.crack_length

    @property
    def crack_anchor(self):
        return "left"

    def initial_phi(self):
        x = self.x_of()[None, :]
        dx = np.maximum(x - self.crack_length, 0.0)
        return crack_profile(np.sqrt(dx * dx + self.y[:, None] ** 2), self.crack_width)


def _without(hook):
    """_Complete with one required hook removed (its abstract declaration inherited from Setup)."""
    ns = {k: v for k, v in vars(_Complete).items() if k not in (hook, "__dict__", "__weakref__")}
    return type(f"Missing_{hook}", (Setup,), ns)


@pytest.mark.parametrize("hook", ["name", "boundaries", "default_crack_length", "initial_phi", "seed_tip_x",
                                  "crack_anchor"])
def test_a_subclass_missing_a_required_hook_is_refused(hook):
    cls = _without(hook)
    with pytest.raises(TypeError, match=rf"abstract method.*\b{hook}\b"):
        cls(ModelParameters(), 10.0, 20.0, H)


def test_the_base_class_itself_is_abstract_and_a_complete_subclass_gets_the_shared_code():
    with pytest.raises(TypeError):
        Setup(ModelParameters(), 10.0, 20.0, H)
    st = _Complete(ModelParameters(), 10.0, 20.0, H, noise=0.0)
    assert st.crack_length == pytest.approx(5.0) and st.seed_end == pytest.approx(7.0)
    assert st.grid.ny % 2 == 1 and st.y0 == pytest.approx(-5.0)
    assert not st.treadmill and st.extra_columns == () and not st.measures_gamma
    assert st.describe()["kind"] == "test" and st.describe()["treadmill"] is False
    s = State.zeros(st.grid)
    s.extra["x0"] = 0.0
    assert st.treadmill_shift(s, 15.0, t=1.0) == 0 and st.observe(s, {}) == {}
    assert st.crack_at_end(s, st.grid.width - 1.0) and not st.crack_at_end(s, st.grid.width - 6.0)
    phi = st.initial_phi()
    assert st.analysis_window(phi, 0.0)[0] is phi
    ff = st.far_field()
    assert set(ff) == {"phi", "ux", "uy", "vx", "vy", "ax", "ay"} and np.array_equal(ff["uy"], st.strain * st.y)


def _pair():
    p = ModelParameters(energy="linear")
    return (StripSetup(p, 10.0, 40.0, H, w_over_gamma0=1.5, noise=0.0),
            CenteredSetup(p, 10.0, 40.0, H, w_over_gamma0=1.5, crack_length=6.0, noise=0.0))


def test_both_setups_are_setups_and_build_setup_returns_them():
    for kind, cls in (("strip", StripSetup), ("centered", CenteredSetup)):
        assert setup_class(kind) is cls and issubclass(cls, Setup) and cls.name == kind
        cfg = config_from_dict({"grid": {"height": 10.0, "width": 40.0}, "setup": {"kind": kind},
                                "model": {"energy": "linear"}})
        st = build_setup(cfg)
        assert type(st) is cls and st.describe()["kind"] == kind
    with pytest.raises(ValueError, match="setup.kind"):
        setup_class("notch")


def test_both_setups_answer_the_new_attributes_consistently():
    strip, centred = _pair()
    for st in (strip, centred):
        assert isinstance(st.symmetric_about_centre, bool) and isinstance(st.measures_gamma, bool)
        assert isinstance(st.treadmill, bool) and isinstance(st.boundaries, Boundaries)
        assert list(st.describe())[:10] == ["kind", "nx", "ny", "spacing", "height", "width", "delta_y", "strain",
                                            "W_over_Gamma0", "crack_length"]
        assert st.describe()["treadmill"] is st.treadmill
        # the J / Γ columns are written exactly when the analysis is told to read them
        assert st.measures_gamma == ("Gamma_J" in st.extra_columns)
        phi = st.initial_phi()
        # the anchor picks the seed: its tip is the seed's φ = ½ point, crack_width past seed_tip_x
        mask = crack_mask(phi, anchor=st.crack_anchor)
        assert mask.any()
        tip = locate_tip(phi, H, 0.0, st.y0, anchor=st.crack_anchor)
        assert tip.x == pytest.approx(st.seed_tip_x + st.crack_width, abs=1e-9)
        assert st.seed_end == pytest.approx(st.seed_tip_x + 2.0 * st.crack_width)
        # the analysis window ends at the right edge and holds the tip
        win, xw = st.analysis_window(phi, 3.0)
        assert win.shape[0] == phi.shape[0] and xw + (win.shape[1] - 1) * H == pytest.approx(3.0 + st.grid.width)
        assert not snapshot_split(phi, st, 0.0).split  # a straight seed
        # damping: η ≥ 0 everywhere, η at both edges where there is a band
        prof = st.damping_profile(0.0, tip.x)
        assert prof.shape == (st.grid.nx,) and np.all(prof >= 0)
    # the two setups differ exactly where their docs say
    assert strip.treadmill and not centred.treadmill
    assert not strip.symmetric_about_centre and centred.symmetric_about_centre
    assert not strip.measures_gamma and centred.measures_gamma
    assert strip.crack_anchor == "left" and centred.crack_anchor == ((centred.grid.ny - 1) // 2, centred.centre_col)
    assert strip.analysis_window(np.zeros((3, 5)), 1.0)[1] == 1.0
    assert centred.analysis_window(centred.initial_phi(), 0.0)[1] == pytest.approx(centred.x_centre)
    assert strip.seed_tip_x == strip.crack_length and centred.seed_tip_x == centred.x_centre + 6.0


def test_centred_damping_bands_are_symmetric_and_never_behind_the_tip():
    p = ModelParameters(energy="linear")
    st = CenteredSetup(p, 10.0, 40.0, H, crack_length=6.0, damping=DampingBands(0.2, 3.0, 5.0, 20.0))
    assert st.edge_width == 5.0 and st.damping_bands.behind_tip == 0.0
    assert np.array_equal(st.damping_profile(0.0, None), st.damping_profile(0.0, st.x_centre + 15.0))
