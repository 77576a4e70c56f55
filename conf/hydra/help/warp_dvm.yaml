# python -m warp_dvm --help: what the app does, its experiments and groups, and how to start,
# in place of Hydra's stock page (Hydra's own flags stay under --hydra-help); tests/test_app.py
# checks that every conf/experiment/*.yaml is listed here.
app_name: warp_dvm

template: |-
  warp_dvm: a GPU agent-based simulator of diel vertical migration, the daily up-and-down swim
  of plankton (the model of Morales et al., "Emergent collective dynamics from motile
  photokinetic organisms"): photokinetic, gyrotactic swimmers with excluded volume in a periodic
  water column under a day-night light cycle, in NVIDIA Warp kernels on CUDA or the CPU. A run
  writes run.zarr (C_h(z, t), the target depth, the tracked swimmers, the config), summary.json
  (mu / Lz, alpha, the regime) and its figures into outputs/DATE/TIME/.

  Usage: python -m warp_dvm [+experiment=NAME] [GROUP=OPTION ...] [KEY=VALUE ...]

  == Experiments: +experiment=NAME (conf/experiment/) ==
    surface_accumulation  the swarm in the upper tenth, peak at H and at the surface (Figs. 3a, 4a)
    shallow_dvm           a thin layer trapped at the niche H, shallow dives (Figs. 3b, 4b)
    deep_dvm              deep daily excursions tracking the isolume, a tail to depth (Figs. 3c, 4c)
    sinking               a progressive descent, a broad flat n(z) below H (Figs. 3d, 4d)
    single_swimmer_dark   one swimmer in constant darkness for a day (Fig. 2a)
    single_swimmer_light  the same swimmer under the day-night cycle (Fig. 2b)
    two_species           a deep migrator and a surface dweller sharing the column
    gyrotactic_trapping   gyrotactic swimmers trapped in a layer of strong shear (no light)

  == Groups ==
    flow=KIND                 the background flow: none (the default), uniform, linear_shear,
                              shear_layer, taylor_green, gridded (a field from a Zarr or netCDF file)
    +sweep=phase_diagram      the paper's Pe x W grid (Fig. 5): with -m one Hydra job a point, with
                              sweep.mode=batched all 120 points in one Simulation
    hydra/launcher=slurm_gpu  a multirun's jobs on a Slurm cluster, one GPU each (the [slurm] extra)
  run.scale=auto|paper|small is a key, not a group: auto runs the paper scale (N = 10^4 in
  200 x 200) on a GPU and the small one (N = 400 in 40 x 40) on a CPU.

  == Keys ==
  Any key of the config as KEY=VALUE (swarm.n=20000, motility.pe=10, run.seed=3, run.days=2, ...);
  docs/parameters.md documents each. --cfg job prints the config a run would use, its scale
  resolved on this machine, without running it.

  == Examples ==
    python -m warp_dvm +experiment=deep_dvm
    python -m warp_dvm +experiment=sinking swarm.n=2000 run.days=2 hydra.run.dir=runs/sinking
    python -m warp_dvm -m +experiment=deep_dvm strategy.h=200,400,800

  After a run: python -m warp_dvm.analyze RUN_DIR [analysis.KEY=VALUE ...] redoes the analysis,
  python -m warp_dvm.export RUN_DIR --to run.nc writes netCDF files, and
  python -m warp_dvm.reproduce measures the paper's claims.

  == Flags ==
    --cfg job     print the config a run would use (--cfg hydra: Hydra's settings)
    -m            a multirun: one job for each value of a comma-separated KEY=A,B,C
    --hydra-help  Hydra's own flags and help
