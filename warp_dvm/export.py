"""``python -m warp_dvm.export RUN_DIR --to OUT.nc [key=value ...]``: a run as netCDF files.

Writes two netCDF-3 files (64-bit offset, through scipy: every netCDF tool reads them):

  OUT.nc               the run's Dataset as warp_dvm.open_run gives it: C_h(time, z), z_star,
                       n_active, p_up_mean, the depth bins and their bounds, and the tracked
                       swimmers as track_position(time, track, xyz), track_orientation, track_w
  OUT_trajectories.nc  the same tracks in CF's trajectory layout, dims (trajectory, obs), as
                       Parcels and OpenDrift write them (not written for a run of no tracks)

The store's mappings and lists (config, analysis, writers, ...) are JSON text attributes there,
named by the attribute warp_dvm_json_attributes; warp_dvm.decoded_attrs(xarray.open_dataset(...))
gives them back. Units are the model's (sigma, tau_G) unless output.sigma_m=METRES and
output.tau_g_s=SECONDS (the organism's body size and gyrotactic time) are given here or were in
the run's config: then metres and seconds, time in seconds since the run's start.

Each file is written beside its target and renamed into place once both are whole, so a failed
export leaves whatever was there before as it was.
"""

from __future__ import annotations

import argparse
import os
import sys
import uuid
from pathlib import Path

from .command_line import parse_overrides, plain_text
from .config import ConfigError
from .store_files import PARTIAL_SUFFIX, StoreError

#: The keys the export takes: the units it writes in.
EXPORT_KEYS = ("output.sigma_m", "output.tau_g_s")


def trajectories_path(target: Path) -> Path:
    """Where the trajectories of an export to ``target`` go: OUT.nc -> OUT_trajectories.nc."""
    return target.with_name(f"{target.stem}_trajectories{target.suffix or '.nc'}")


def export_run(run_dir: str | Path, target: str | Path, overrides: dict | None = None) -> list[Path]:
    """Write the run at ``run_dir`` to ``target`` and its trajectories beside it (module
    docstring); returns the paths written. ``overrides``: ``output.sigma_m`` and
    ``output.tau_g_s``, both or neither."""
    from .dataset import open_run, trajectories
    from .store import RunStore

    overrides = dict(overrides or {})
    target = Path(target)
    if target.is_dir():
        raise ConfigError("--to", f"{target} is a folder; name the file to write (e.g. {target / 'run.nc'})")
    if not target.parent.is_dir():
        raise ConfigError("--to", f"{target.parent} is not a folder")
    store = RunStore.open(run_dir)
    units = {}
    if overrides:
        units = {"sigma_m": overrides.get("output.sigma_m"), "tau_g_s": overrides.get("output.tau_g_s")}
    ds = open_run(store, **units)
    if ds.sizes.get("track", 0) == 0:  # netCDF-3 has no empty fixed dimension
        ds = open_run(store, tracks=False, **units)
    jobs = [(ds, target)]
    if "track_position" in ds:
        jobs.append((trajectories(ds), trajectories_path(target)))
    partial, path = [], target
    try:
        for data, path in jobs:
            tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}{PARTIAL_SUFFIX}")
            partial.append(tmp)
            data.to_netcdf(tmp, engine="scipy")
        for (_, path), tmp in zip(jobs, partial):
            os.replace(tmp, path)
    except OSError as err:
        err.filename = str(path)  # the file meant, not the one beside it
        raise
    finally:
        for tmp in partial:
            tmp.unlink(missing_ok=True)
    return [path for _, path in jobs]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m warp_dvm.export", description=plain_text(__doc__),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=Path, help="a run folder (holding run.zarr) or the store itself")
    parser.add_argument("overrides", nargs="*", metavar="key=value",
                        help="output.sigma_m=METRES output.tau_g_s=SECONDS: write in metres and seconds")
    parser.add_argument("--to", type=Path, required=True, metavar="OUT.nc",
                        help="the file of the run's Dataset; the trajectories go to OUT_trajectories.nc")
    args = parser.parse_intermixed_args(argv)  # the overrides before or after --to
    try:
        overrides = parse_overrides(args.overrides, EXPORT_KEYS, "export")
        written = export_run(args.run_dir, args.to, overrides)
    except (ConfigError, StoreError) as err:
        print(f"warp_dvm: error: {' '.join(str(err).split())}", file=sys.stderr)
        return 2
    except OSError as err:  # a full disk: what was there before is as it was
        print(f"warp_dvm: error: {err.filename or args.to}: cannot write ({err.strerror or err})", file=sys.stderr)
        return 1
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
