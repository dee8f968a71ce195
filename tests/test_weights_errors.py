"""Every way of giving weights fails with exit 2 and one line when the file is missing, cut short or of
another model: a card, the .safetensors beside it, and a `scarp train` run folder."""

import json
import shutil

import pytest

from conftest import REPO, run_scarp

MUG = REPO / "weights" / "mug.json"
EXAMPLE = REPO / "examples" / "mug_partial.ply"


def _run_folder(folder, *, weights_bytes=None):
    card = json.loads(MUG.read_text())
    folder.mkdir()
    (folder / "config.json").write_text(json.dumps(dict(kind="scarp", category="mug", model=card["config"],
                                                        data_recipe=card["data"]["recipe"])))
    if weights_bytes is not None:
        (folder / "model.safetensors").write_bytes(weights_bytes)
    return folder


def _installed(folder, *, weights_bytes):
    folder.mkdir()
    shutil.copy(MUG, folder / "mug.json")
    (folder / "mug.safetensors").write_bytes(weights_bytes)
    return folder / "mug.json"


def _whole():
    return (REPO / "weights" / "mug.safetensors").read_bytes()


CASES = {
    "run folder, weights truncated": lambda tmp: _run_folder(tmp / "run", weights_bytes=_whole()[: len(_whole()) // 2]),
    "run folder, weights missing": lambda tmp: _run_folder(tmp / "run"),
    "run folder, weights of another model": lambda tmp: _run_folder(
        tmp / "run", weights_bytes=(REPO / "weights" / "classifier.safetensors").read_bytes()),
    "run folder, config not JSON": lambda tmp: (_run_folder(tmp / "run", weights_bytes=_whole()) / "config.json").write_text("{")
    and tmp / "run",
    "card, weights truncated": lambda tmp: _installed(tmp / "w", weights_bytes=_whole()[:1000]),
    "card, weights of another model": lambda tmp: _installed(
        tmp / "w", weights_bytes=(REPO / "weights" / "bowl.safetensors").read_bytes()),
    "safetensors file, its card missing": lambda tmp: (tmp / "lone.safetensors").write_bytes(_whole())
    and tmp / "lone.safetensors",
    "card, missing": lambda tmp: tmp / "nothing.json",
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_weights_exit_2_with_one_line(case, tmp_path):
    weights = CASES[case](tmp_path)
    out = tmp_path / "out.ply"
    done = run_scarp("complete", str(EXAMPLE), "-o", str(out), "--weights", str(weights))
    stderr = done.stderr.decode()
    assert done.returncode == 2, stderr
    assert "Traceback" not in stderr
    assert len(stderr.strip().splitlines()) == 1, stderr
    assert not out.exists()
