"""``python -m warp_dvm.render RUN``: a snapshot drawn, a video over the snapshots, bad input in
one line, and a render that fails leaving what was there before. One tiny run (30 swimmers,
300 steps) serves every test."""

import errno
import hashlib

import matplotlib.image
import numpy as np
import pytest

from warp_dvm import Config, render
from warp_dvm.runner import run_experiment


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    path = tmp_path_factory.mktemp("render")
    cfg = Config.from_dict({"swarm": {"n": 30}, "domain": {"lx": 8.0, "ly": 8.0, "lz": 200.0},
                            "strategy": {"h": 100.0}, "run": {"steps": 300, "device": "cpu"},
                            "output": {"every": 50, "snapshots_every": 100, "bins": 20, "tracks": 0,
                                       "figures": False}})
    run_experiment(cfg, path, progress=False)
    return path


def test_a_snapshot_and_a_video(run_dir, tmp_path, capsys):
    """The last snapshot as a picture (coloured by phenotype), and a video of every snapshot,
    whose kind (MP4 with ffmpeg, else GIF) the output names."""
    assert render.main([str(run_dir), "--colour", "phenotype", "--video", "--out", str(tmp_path)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0] == f"picture: {tmp_path / 'snapshot_300.png'}"
    assert lines[1].startswith("video, ") and "4 frames" in lines[1]
    assert ("MP4 (ffmpeg)" in lines[1]) == lines[1].endswith("snapshots.mp4")
    image = matplotlib.image.imread(tmp_path / "snapshot_300.png")
    assert image.shape[0] > 500 and image.shape[1] > 1000 and np.ptp(image[..., :3]) > 0.5
    video = tmp_path / lines[1].rsplit(": ", 1)[1].split("/")[-1]
    assert video.stat().st_size > 10_000
    if video.suffix == ".gif":
        from PIL import Image

        assert Image.open(video).n_frames == 4
    assert not list(tmp_path.glob(".*"))  # no partial file left


@pytest.mark.parametrize("args, message", [
    (["--colour", "size"], "--colour: unknown colouring 'size': use depth, phenotype, species"),
    (["--snapshot", "9"], "snapshot 9: {run}/snapshots.gsd holds 4 (0 to 3, or -1 for the last)"),
    (["--replica", "2"], "--replica: the snapshots hold replicas 0 to 0, not 2"),
    (["--bogus"], "unrecognized arguments: --bogus"),
])
def test_bad_input_is_one_line(run_dir, capsys, args, message):
    assert render.main([str(run_dir), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"warp_dvm.render: error: {message.format(run=run_dir)}"]


def test_a_run_without_snapshots_is_one_line(tmp_path, capsys):
    assert render.main([str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        f"warp_dvm.render: error: {tmp_path}/snapshots.gsd: no snapshots (a run writes them with "
        f"output.snapshots_every=STEPS)"]


def test_a_failed_render_leaves_what_was_there(run_dir, tmp_path, capsys, monkeypatch):
    """A write that fails half-way (a full disk) ends in one line, exit 1, with the picture of an
    earlier render and the snapshots as they were, and no partial file beside them."""
    assert render.main([str(run_dir), "--out", str(tmp_path)]) == 0
    picture = tmp_path / "snapshot_300.png"
    before = picture.read_bytes()
    snapshots = hashlib.sha256((run_dir / "snapshots.gsd").read_bytes()).hexdigest()
    from matplotlib.figure import Figure

    def full_disk(self, path, **kw):
        with open(path, "wb") as f:
            f.write(b"half a picture")
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(Figure, "savefig", full_disk)
    capsys.readouterr()
    assert render.main([str(run_dir), "--colour", "species", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("warp_dvm.render: error: ") and "No space left" in err[0]
    assert picture.read_bytes() == before
    assert hashlib.sha256((run_dir / "snapshots.gsd").read_bytes()).hexdigest() == snapshots
    assert sorted(p.name for p in tmp_path.iterdir()) == ["snapshot_300.png"]
