"""A drop's bounces read off its history (dynamics/bounces.py): the dominant frequency of a
known signal, the contact time of a known gap history, and the table of a ringing sphere's
bounce through the CLI (its JSON contract)."""

import json
import math

import numpy as np
import pytest

from leidensweep.cli import main
from leidensweep.dynamics.bounces import _contact_time, dominant_frequency


def test_the_dominant_frequency_of_a_sine_on_a_trend():
    """300 Hz on a linear trend, sampled unevenly: the periodogram's peak within its
    resolution (1 / duration)."""
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0.0, 0.05, 600))
    x = 2.0 * t + 0.1 * np.sin(2 * np.pi * 300.0 * t)
    assert dominant_frequency(t, x) == pytest.approx(300.0, abs=1.0 / 0.05)


@pytest.mark.parametrize("f0", [800.1, 1436.0, 2208.8])
def test_the_dominant_frequency_is_refined_between_the_spectral_samples(f0):
    """A decaying tone (5.6-15 cycles) between the resolution's bins (1 / 7 ms = 143 Hz) on
    a compression's cubic envelope, as a bounce's gap: found to 1 % of that resolution, where
    the largest sample of the plain periodogram is off by up to half of it."""
    rng = np.random.default_rng(1)
    t = np.sort(rng.uniform(0.0, 7e-3, 900))
    s = t / 7e-3
    envelope = 10.0 - 30.0 * s * (1.0 - s) + 4.0 * s**3
    x = envelope + 0.05 * np.exp(-t / 5e-3) * np.sin(2 * np.pi * f0 * t + 0.3)
    assert dominant_frequency(t, x) == pytest.approx(f0, abs=0.01 / 7e-3)


def test_the_contact_time_interpolates_its_crossings():
    """A gap 1 - sin(pi t) below 0.5 for t in (1/6, 5/6): 2/3, to the linear interpolation's
    error at the crossings."""
    t = np.linspace(0.0, 1.0, 2001)
    assert _contact_time(t, 1.0 - np.sin(np.pi * t), 0.5) == pytest.approx(2.0 / 3.0, abs=1e-6)


def _drop(capsys, *args):
    """`leidensweep drop ARGS` in this process: (exit status, stdout, stderr)."""
    code = main(["drop", *args])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("flag, value, field", [("--damping", "-0.1", "damping"),
                                                ("--damping", "nan", "damping"),
                                                ("--contact-stiffness", "0.5", "contact-stiffness"),
                                                ("--bounces", "0", "bounces"),
                                                ("--bounces", "2.5", "bounces"),
                                                ("--elasticity", "elastic", "elasticity")])
def test_bad_ringing_input_is_one_line_and_exit_2(capsys, flag, value, field):
    args = ("--elasticity", "dynamic", flag, value) if flag != "--elasticity" else (flag, value)
    code, _, err = _drop(capsys, *args)
    assert code == 2, err
    assert field in err and len(err.strip().splitlines()) == 1, err


def test_a_ringing_drop_reports_its_elasticity_and_bounces_in_json(capsys):
    """The worked sphere released at 0.3 m/s, stopped at 2 ms (in free fall): the JSON says
    which elasticity it used and why, and lists the (unfinished) bounce with every field."""
    code, out, err = _drop(capsys, "--elasticity", "auto", "--velocity", "0.3", "--t-end", "2e-3", "--format", "json",
                           "--quiet")
    assert code == 0, err
    d = json.loads(out)
    assert d["elasticity"] == "dynamic" and "periods of the lowest mode" in d["elasticity_reason"]
    assert d["outcome"] == "running" and d["ringing"]["modes"] > 5
    assert math.isclose(d["ringing"]["lowest_mode_hz"], 247.4, rel_tol=2e-3)
    (b,) = d["bounces"]
    assert set(b) >= {"impact_velocity", "rebound_velocity", "restitution", "contact_time", "max_compression_m",
                      "min_gap_m", "apex_height_m", "touched", "frequency_hz", "peak_strain"}
    assert b["complete"] is False and b["apex_height_m"] is None


def _history(t_stop):
    """A synthetic ringing history: free fall onto the plate from 1 (Hertzian units), a
    compression below the contact height 0.1 between t = 1 and 1.2, the rebound at the
    speed it hit with, to its apex at t = 2.2; cut at t_stop."""
    from types import SimpleNamespace

    t = np.linspace(0.0, t_stop, 400)
    V = np.where(t < 1.0, -t, np.where(t < 1.2, -1.0 + 10.0 * (t - 1.0), 1.0 - (t - 1.2)))
    g = np.where(t < 1.0, 1.0 - 0.5 * t**2, np.where(t < 1.2, 0.05, 0.5))
    z = np.zeros_like(t)
    return SimpleNamespace(t=t, V=V, min_gap=g, force=np.where((t >= 1.0) & (t < 1.2), 5.0, 0.0),
                           h_center=g, h0=g, r_neck=z, r_contact=z)


@pytest.mark.parametrize("t_stop, over", [(1.1, False), (1.8, True)])
def test_a_run_stopped_inside_a_compression_gives_no_restitution(t_stop, over):
    """Cut inside the compression (a run that failed there, or reached t_end), the bounce has
    no rebound speed, restitution or contact time (NaN, null in JSON): a 1 m/s ringing run
    that failed mid-contact reported restitution 0.  Cut after lift-off, they are measured."""
    from types import SimpleNamespace

    from leidensweep.dynamics.bounces import bounce_table

    units = SimpleNamespace(scales=SimpleNamespace(delta_H=1.0), T=1.0)
    b = bounce_table(_history(t_stop), (), units, 0.0, 0.1, 0.1)[0]
    assert b["touched"] and not b["complete"]
    assert b["impact_velocity"] == pytest.approx(1.0, abs=0.05)
    if over:
        assert b["restitution"] == pytest.approx(1.0, abs=0.05) and b["contact_time"] == pytest.approx(0.2, abs=0.01)
    else:
        assert all(math.isnan(b[k]) for k in ("rebound_velocity", "restitution", "contact_time"))
