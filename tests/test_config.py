"""Config parsing: grids, units, and every validation error with its message."""

from pathlib import Path

import numpy as np
import pytest

from leidensweep.config import ConfigError, load, loads, parse_quantity


def problems(text):
    with pytest.raises(ConfigError) as e:
        loads(text, source="c.toml")
    return e.value.problems


def test_product_grid_with_units_and_specs():
    c = loads('[material]\nnu = 0.3\n[grid]\nR = {log = ["2 mm", "20 mm"], num = 3}\n'
              'E = [1e4, "50 kPa"]\n')
    assert c.dims == ("R", "E") and c.shape == (3, 2)
    np.testing.assert_allclose(c.axes[0].values, [2e-3, np.sqrt(4e-5), 2e-2])
    np.testing.assert_allclose(c.axes[1].values, [1e4, 5e4])
    pts = c.points()
    assert len(pts) == 6 and pts[1] == {"R": 2e-3, "E": 5e4}
    assert c.material == {"nu": 0.3} and c.dimensional


def test_zip_grid_and_lin_spec():
    c = loads('[grid]\nmode = "zip"\nR = {lin = [1e-3, 3e-3], num = 3}\nE = [1e4, 2e4, 3e4]\n')
    assert c.dims == ("point",) and c.shape == (3,)
    assert c.points()[2] == {"R": pytest.approx(3e-3), "E": 3e4}


def test_lam_grid():
    c = loads("[grid]\nlam = {log = [1e-12, 1e6], num = 19}\n")
    assert not c.dimensional and c.axes[0].values[0] == pytest.approx(1e-12)


@pytest.mark.parametrize("text,unit", [("7 mm", 7e-3), ("7mm", 7e-3), ("7e-3", 7e-3), ("3 um", 3e-6)])
def test_length_units(text, unit):
    assert parse_quantity(text, "R") == pytest.approx(unit)


def test_other_units():
    assert parse_quantity("50 kPa", "E") == 5e4
    assert parse_quantity("1 g/cm^3", "rho_solid") == pytest.approx(1000)
    assert parse_quantity("20 uPa s", "eta") == pytest.approx(2e-5)
    assert parse_quantity("2.6 MJ/kg", "latent_heat") == pytest.approx(2.6e6)


def test_every_problem_at_once_with_locations():
    p = problems('[scene]\nmodle = "rigid"\npreset = "fastest"\nmax_iter = 0\n'
                 '[material]\nE = "50 kbar"\nnu = 0.7\nYoung = 3\n'
                 '[grid]\nR = {log = [1e-3, 2e-3], num = 0}\nE2 = [1]\n[extra]\n')
    text = "\n".join(p)
    assert "c.toml: [scene] modle: unknown key (did you mean 'model'?)" in p
    assert "c.toml: [scene] preset = 'fastest': allowed fast | default | fine | reference | deformed" in p
    assert "[scene] max_iter = 0: allowed" in text
    assert "[material] E: unit 'kbar' not accepted for E" in text
    assert "[material] nu: nu = 0.7 is out of range: allowed -1 < nu <= 0.5" in text
    assert "[material] Young: unknown key" in text
    assert "[grid] R.num: empty grid: num = 0" in text
    assert "[grid] E2: unknown axis (did you mean 'E'?)" in text
    assert "[extra]: unknown section" in text
    assert len(p) == 9


@pytest.mark.parametrize("text,needle", [
    ("[grid]\nlam = [1e-3]\nR = [1e-3]\n", "cannot be mixed with dimensional axes"),
    ("[grid]\nlam = [0.0, 1.0]\n", "lambda = 0.0 is out of range"),
    ("[grid]\nR = []\n", "empty list"),
    ("[grid]\n", "empty grid"),
    ("[grid]\nE = {log = [-1, 1e4], num = 3}\n", "bounds must be > 0"),
    ("[grid]\nE = {log = [1, 1e4], num = 2.5}\n", "expected an integer"),
    ("[grid]\nE = {logg = [1, 1e4], num = 2}\n", "did you mean 'log'?"),
    ("[grid]\nR = [true]\n", "expected a number"),
    ("[grid]\nmode = \"zip\"\nR = [1e-3, 2e-3]\nE = [1e4]\n", "equal lengths"),
    ("[grid]\nmode = \"grid\"\nR = [1e-3]\n", "allowed \"product\" or \"zip\""),
    ("[material]\nR = 1e-3\n[grid]\nR = [1e-3]\n", "also fixed in [material]"),
    ("[grid]\nR = [1e-3, 1e-3]\n", "repeated values"),
    ("[grid]\nR = [\"1 kg\"]\n", "unit 'kg' not accepted for R"),
    ("[scene]\nmodel = 3\n[grid]\nR = [1e-3]\n", "[scene] model = 3"),
    ("[grid\n", "not valid TOML"),
    ("[scene]\nmodel = \"fem\"\n[grid]\nlam = [1e-8]\n", "also depends on lH_over_R"),
])
def test_single_problems(text, needle):
    p = problems(text)
    assert any(needle in line for line in p), p
    assert all(line.startswith("c.toml") for line in p)


def test_shipped_configs_validate():
    from pathlib import Path

    files = sorted(Path(__file__).resolve().parents[1].joinpath("configs").glob("*.toml"))
    assert len(files) >= 6
    for f in files:
        c = load(f)
        assert c.name == f.stem and len(c.points()) >= 1


def test_digest_tracks_content_not_comments():
    a = loads("[grid]\nR = [1e-3, 2e-3]\n")
    b = loads("# comment\n[grid]\nR = [\"1 mm\", 2e-3]\n")
    c = loads("[grid]\nR = [1e-3, 3e-3]\n")
    assert a.digest() == b.digest() != c.digest()


# -- unbounded or hostile input ------------------------------------------------------------
def test_device_and_binary_files_are_refused(tmp_path):
    with pytest.raises(ConfigError, match="not a regular file"):
        load("/dev/zero")
    f = tmp_path / "bin.toml"
    f.write_bytes(b"\xff\xfe\x00[scene]")
    with pytest.raises(ConfigError, match="not UTF-8"):
        load(f)
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * (2 << 20))
    with pytest.raises(ConfigError, match="larger than"):
        load(big)


@pytest.mark.parametrize("grid", ["R = { log = [1e-3, 1e-1], num = 10000000 }",
                                  "R = { log = [1e-3, 1e-1], num = 1000000000000 }",
                                  "R = { log = [1e-3, 1e-1], num = 2000 }\nE = { log = [1e3, 1e6], num = 2000 }"])
def test_huge_grid_refused_before_planning(grid):
    with pytest.raises(ConfigError) as e:
        loads(f"[grid]\n{grid}\n")
    msg = str(e.value)
    assert "what this machine holds" in msg and "GB of memory" in msg and "--max-points" in msg


def test_default_grid_limit_is_what_the_machine_holds(monkeypatch):
    """The default limit comes from the estimate against the machine: half the memory for the
    records, the free disk for the checkpoints; a machine with 20x the memory holds more."""
    from leidensweep import config

    monkeypatch.setattr(config, "_machine", lambda folder=".": (24e9, 1e12))
    small = config.default_max_points()
    assert small == int(0.5 * 24e9 / config._MEMORY_BYTES_PER_POINT) < 1_000_000
    msg = config.grid_size_problem(1_000_000)
    assert msg.startswith("1,000,000 grid points exceed 600,000")
    monkeypatch.setattr(config, "_machine", lambda folder=".": (480e9, 5e9))   # disk-bound now
    assert config.default_max_points() == int(5e9 / config._DISK_BYTES_PER_POINT)
    assert config.grid_size_problem(400_000) is None


def test_the_grid_limit_is_measured_on_the_outputs_disk(tmp_path, monkeypatch, capsys):
    """The checkpoints go beside the output, so its disk (not the working folder's) bounds the
    grid: a nearly full output disk refuses a grid that the working folder's disk would hold."""
    import shutil

    from leidensweep.cli import main

    full = tmp_path / "full"
    full.mkdir()
    real = shutil.disk_usage

    def usage(p):
        u = real(p)
        return u._replace(free=5_000_000) if Path(p).resolve() == full.resolve() else u._replace(free=10**13)

    monkeypatch.setattr(shutil, "disk_usage", usage)
    text = "[scene]\nmodel = \"rigid\"\n[grid]\nR = { log = [1e-3, 1e-1], num = 40 }\nE = { log = [1e3, 1e6], num = 40 }\n"
    cfg = tmp_path / "g.toml"
    cfg.write_text(text)
    assert loads(text, folder=tmp_path).shape == (40, 40)           # a roomy disk holds 1,600 points
    with pytest.raises(ConfigError, match="1,600 grid points exceed 454"):
        loads(text, folder=full / "not-yet" / "made")                # measured where it will be made
    assert main(["run", str(cfg), "-o", str(full / "g.nc"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "output's disk" in err[0] and "1,600 grid points" in err[0], err
    assert not (full / "g.nc").exists()


def test_grid_limit_can_be_raised():
    cfg = loads("[grid]\nR = { log = [1e-3, 1e-1], num = 30 }\nE = { log = [1e3, 1e6], num = 30 }\n",
                max_points=1000)
    assert cfg.shape == (30, 30)
    with pytest.raises(ConfigError, match="900 grid points exceed 100, the limit given"):
        loads("[grid]\nR = { log = [1e-3, 1e-1], num = 30 }\nE = { log = [1e3, 1e6], num = 30 }\n",
              max_points=100)


@pytest.mark.parametrize("model", ["auto", "fem"])
def test_cylinder_needs_a_sphere_free_model(model):
    with pytest.raises(ConfigError, match="for geometry cylinder"):
        loads(f"[scene]\nmodel = \"{model}\"\ngeometry = \"cylinder\"\n[grid]\nR = [0.01, 0.02]\n")


def test_lambda_axis_outside_accepted_range():
    with pytest.raises(ConfigError, match="1e-20 <= lambda <= 1e\\+20"):
        loads("[grid]\nlam = [1e-30, 1.0]\n")


def test_a_value_python_cannot_read_is_one_line():
    """An integer of 200,000 digits is valid TOML that Python refuses to convert: one line
    naming the config, not an internal error."""
    from leidensweep.config import ConfigError, loads

    with pytest.raises(ConfigError, match="cannot be read"):
        loads('[scene]\nmodel = "halfspace"\n[grid]\nR = [' + "9" * 200000 + "]\n")


def test_one_value_in_two_units_is_a_repeated_axis_value():
    """7 mm and 0.7 cm are one radius: refused as a repeat, not solved twice."""
    from leidensweep.config import ConfigError, loads

    with pytest.raises(ConfigError, match="repeated values"):
        loads('[scene]\nmodel = "halfspace"\n[grid]\nR = ["7 mm", "0.7 cm"]\n')
