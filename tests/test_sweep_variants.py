"""Sweep files beyond a product of axes: variants, and config entries that are globs."""

from __future__ import annotations

from pathlib import Path

import pytest

from stlc.errors import ConfigError
from stlc.sweep import load_sweep
from tests.sweep_helpers import SPECS, write_sweep

TWO = (
    'variants = [{ "learning.state" = "tau" }, '
    '{ "learning.state" = "product", "learning.protocol" = "long" }]'
)


def test_variants_follow_the_axes_in_every_key(tmp_path: Path) -> None:
    sweep = load_sweep(write_sweep(tmp_path, {"task.delta": [0, 1]}, extra=TWO))
    keys = [c.key for c in sweep.cells]
    assert len(keys) == 4 and keys[1] == (
        "reach-1A learning.episodes=60 evaluation.rollouts=20 task.delta=0 "
        'learning.state="product" learning.protocol="long"'
    )
    assert sweep.cells[1].document["learning"]["protocol"] == "long"
    assert sweep.cells[0].document["learning"]["protocol"] == "authors"  # the config's own
    assert dict(sweep.axes)["learning.state"] == ("tau", "product")


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ("variants = []", "non-empty list of tables"),
        ("variants = [{}]", r"variants\[0\]: a variant sets no key"),
        ('variants = [{ "task.delta" = 1 }]', r"\['task.delta'\] are axes already"),
        ('variants = [{ "learning.state" = "tau" }, { "learning.state" = "tau" }]', "twice"),
        ('variants = [{ "delta" = 1 }]', r"variants\[0\]: axis 'delta'"),
    ],
)
def test_bad_variants_are_refused(tmp_path: Path, extra: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_sweep(write_sweep(tmp_path, {"task.delta": [0]}, extra=extra))


def test_config_globs_expand_in_sorted_order(tmp_path: Path) -> None:
    sweep = load_sweep(write_sweep(tmp_path, configs=("*-1A.toml",)))
    stems = [Path(c).stem for c in sweep.configs]
    assert stems == sorted(p.stem for p in SPECS.glob("*-1A.toml")) and len(stems) > 1
    with pytest.raises(ConfigError, match="matches no file"):
        load_sweep(write_sweep(tmp_path, configs=("nothing-*.toml",)))
    twice = r"sweep\.configs: the config .*reach-1A.toml is given twice"
    with pytest.raises(ConfigError, match=twice):
        load_sweep(write_sweep(tmp_path, configs=("*-1A.toml", "reach-1A.toml")))


def _local_configs(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("reach-1A.toml", "reach.stl"):
        (folder / name).write_text((SPECS / name).read_text())


def test_a_glob_is_relative_to_the_sweep_folder_whose_name_is_no_pattern(tmp_path: Path) -> None:
    folder = tmp_path / "runs[1]"  # brackets in the folder, not in the entry
    _local_configs(folder)
    (folder / "dir.toml").mkdir()  # a directory that the glob matches is no config
    (folder / "s.toml").write_text('[sweep]\nconfigs = ["*.toml"]\nseeds = 1\n')
    sweep = load_sweep(folder / "s.toml")  # the sweep file itself is not one of its configs
    assert [Path(c).name for c in sweep.configs] == ["reach-1A.toml"]


def test_a_glob_that_matches_another_sweep_file_is_refused_by_name(tmp_path: Path) -> None:
    _local_configs(tmp_path)
    (tmp_path / "other.toml").write_text('[sweep]\nconfigs = ["reach-1A.toml"]\nseeds = 1\n')
    (tmp_path / "s.toml").write_text('[sweep]\nconfigs = ["*.toml"]\nseeds = 1\n')
    with pytest.raises(ConfigError, match=r"other.toml is a sweep file, not an experiment config"):
        load_sweep(tmp_path / "s.toml")
    (tmp_path / "s.toml").write_text('[sweep]\nconfigs = ["reach-1A.toml", " "]\nseeds = 1\n')
    with pytest.raises(ConfigError, match="non-empty list of paths"):
        load_sweep(tmp_path / "s.toml")


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("../secret.stl", "must be a path inside the config's directory"),
        ("/etc/passwd", r"must name a .stl spec file, got '/etc/passwd'"),
    ],
)
def test_a_variant_cannot_point_the_spec_outside_the_config(
    tmp_path: Path, spec: str, message: str
) -> None:
    _local_configs(tmp_path / "cfg")
    (tmp_path / "secret.stl").write_text("secret line that must never be quoted\n")
    (tmp_path / "cfg" / "s.toml").write_text(
        '[sweep]\nconfigs = ["reach-1A.toml"]\nseeds = 1\n'
        f'variants = [{{ "task.spec" = "{spec}" }}]\n'
    )
    with pytest.raises(ConfigError, match=message) as caught:
        load_sweep(tmp_path / "cfg" / "s.toml")
    assert "secret line" not in str(caught.value)
