"""The mutation check: plant plausible bugs, one at a time, in a scratch copy of the project and
run the tests that should catch each.

    python scripts/mutants.py                 # every mutation, then the table
    python scripts/mutants.py --only NAME     # one (or several: --only A --only B)
    python scripts/mutants.py --list          # the mutations, their tests, and whether each still applies
    python scripts/mutants.py --tests tests   # each mutation against the whole suite, not its own tests
    python scripts/mutants.py --write-docs    # ... and the table into docs/testing.md

Each mutation is run without the golden digests (:data:`GOLDEN`: fingerprints of whole runs,
recorded once, which fail on any change of any bit and so would "catch" every mutation without
saying what behaviour broke); ``--exclude`` names other tests to leave out (``--exclude ''``
leaves out none). The table names what was left out.

Each mutation is a file, an exact text in it, the text that replaces it and the tests (pytest
node ids) that should fail. The real tree is never written: each mutation gets a fresh copy
of the project's files in a temporary directory, and pytest runs there with that copy first on
the import path. Before any mutation runs, its selected tests run once on the unmutated copy,
so that a test that fails anyway is not counted as a catch (``--no-baseline`` skips that).

A mutation whose old text is not found exactly once in its file is an error, named, before
anything runs: the code moves, and a mutation that silently no longer applies would report a
catch of nothing. Re-target it by editing its ``old`` text (and ``file``).

Every physics mutation changes a Warp kernel, which is then compiled anew on its first run (some
20 s on a CPU; Warp's kernel cache keeps it, so a second check of the same mutation is faster).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Mutation:
    name: str
    file: str  # relative to the project's root
    old: str  # found exactly once in ``file``
    new: str
    tests: tuple[str, ...]  # pytest node ids, any of which failing is a catch
    bug: str  # what the planted bug is, in words


def M(name, file, old, new, tests, bug):
    return Mutation(name, file, old, new, tuple(tests), bug)


LIGHT = "tests/test_light_strategy.py"
FORCES = "tests/test_forces.py"
DYNAMICS = "tests/test_dynamics.py"
STORE = "tests/test_store.py"
PLUGINS = "tests/test_plugins.py"
PLUGIN_CHECKS = "tests/test_plugin_checks.py"
RELIABILITY = "tests/test_reliability.py"
FLOW = "tests/test_flow.py"
SPECIES = "tests/test_species.py"
CLUSTER = "tests/test_cluster.py"
SCORECARD = "tests/test_scorecard.py"
STORE_READS = "tests/test_store_reads.py"
OBSERVERS = "tests/test_observers.py"

#: The golden digests: each compares a whole run's bits with a fingerprint recorded once, so it
#: fails on any change at all and names no behaviour. Left out of every mutation's tests (and of
#: the baseline) unless ``--exclude`` says otherwise.
GOLDEN = ("test_still_water_changes_no_bit", "test_every_variant_changes_no_bit")

MUTATIONS = [
    # ------------------------------------------------------------------ physics
    M("light-phase-sign", "warp_dvm/light.py",
      "    return 2.0 * wp.pi * fraction - phase",
      "    return 2.0 * wp.pi * fraction + phase",
      [f"{LIGHT}::test_light_matches_model", f"{LIGHT}::test_output_frames_follow_the_configured_phase"],
      "the day's phase angle adds light.phase instead of subtracting it (equal at phase = pi)"),
    M("minimum-image-wraps-z", "warp_dvm/geometry.py",
      "    return wp.vec3(x, y, d[2])",
      "    return wp.vec3(x, y, d[2] - lx * wp.round(d[2] / lx))",
      [f"{FORCES}::test_minimum_image_wraps_x_and_y_and_never_z"],
      "the minimum image also wraps z (with the period of x, as in a cubic box)"),
    M("pair-force-wraps-z", "warp_dvm/variants.py",
      "            d = minimum_image(p - q, params.lx, params.ly)\n            r2 = wp.dot(d, d)\n"
      "            if r2 < params.cutoff2:",
      "            d = minimum_image(p - q, params.lx, params.ly)\n"
      "            d = wp.vec3(d[0], d[1], d[2] - params.lz * wp.round(d[2] / params.lz))\n"
      "            r2 = wp.dot(d, d)\n            if r2 < params.cutoff2:",
      [f"{FORCES}::test_wca_forces_in_a_shallow_column_do_not_wrap_z"],
      "the pair force takes z periodic with the column's depth"),
    M("gyrotaxis-sign", "warp_dvm/motion.py",
      "    return gyrotactic_rate * (UP - wp.dot(UP, p) * p)",
      "    return -gyrotactic_rate * (UP - wp.dot(UP, p) * p)",
      [f"{DYNAMICS}::test_gyrotaxis_reaches_langevin_alignment"],
      "the gyrotactic torque turns swimmers down instead of up"),
    M("rotational-noise-without-2", "warp_dvm/parameters.py",
      "math.sqrt(2.0 * c.rotational_diffusion * dt)",
      "math.sqrt(c.rotational_diffusion * dt)",
      [f"{DYNAMICS}::test_free_rotation_decorrelates_as_exp_minus_2_dr_t"],
      "the rotational noise amplitude is sqrt(D_R dt), not sqrt(2 D_R dt)"),
    M("wca-force-sign", "warp_dvm/forces/wca.py",
      "    return (24.0 * params.epsilon * inv_r6 * (2.0 * inv_r6 - 1.0) * inv_r2) * d",
      "    return -(24.0 * params.epsilon * inv_r6 * (2.0 * inv_r6 - 1.0) * inv_r2) * d",
      [f"{FORCES}::test_wca_forces_match_reference"],
      "the WCA force attracts instead of repelling"),
    M("wca-exponent", "warp_dvm/forces/wca.py",
      "    inv_r6 = inv_r2 * inv_r2 * inv_r2",
      "    inv_r6 = inv_r2 * inv_r2",
      [f"{FORCES}::test_wca_forces_match_reference"],
      "the WCA potential is 8-4 instead of 12-6"),
    M("surface-clamp-removed", "warp_dvm/geometry.py",
      "    return wp.vec3(q[0], q[1], wp.max(q[2], 0.0))",
      "    return wp.vec3(q[0], q[1], q[2])",
      [f"{DYNAMICS}::test_surface_is_never_crossed_and_counts_add_up"],
      "swimmers may swim up through the surface"),
    M("bottom-exit-not-parked", "warp_dvm/geometry.py",
      "        q = wp.vec3(q[0], q[1], park_depth)",
      "        q = wp.vec3(q[0], q[1], q[2])",
      [f"{DYNAMICS}::test_surface_is_never_crossed_and_counts_add_up"],
      "a swimmer that leaves through the bottom stays just below it, within reach of those above"),
    M("phenotype-mean-in-u0", "warp_dvm/parameters.py",
      "mean_w_down=np.array([c.w_down for c in classes], np.float32)",
      "mean_w_down=np.array([c.motility.w * c.motility.u0 for c in classes], np.float32)",
      [f"{DYNAMICS}::test_phenotypes_are_poisson_multiples_of_their_quantum_with_mean_w_w_up"],
      "the phenotypes' mean w_down is W u0 instead of W w_up"),
    M("phenotype-poisson-mean-not-in-quanta", "warp_dvm/initial_state.py",
      "float(wp.poisson(state, mean_w_down[c] / quantum[c]))",
      "float(wp.poisson(state, mean_w_down[c]))",
      [f"{DYNAMICS}::test_phenotypes_are_poisson_multiples_of_their_quantum_with_mean_w_w_up"],
      "the Poisson draw of k_i takes the mean w_down itself, not in units of the quantum"),
    # ------------------------------------------------------------------ plug-ins and parameter sets
    M("strategy-top-speed-too-low", "warp_dvm/strategies/paper.py",
      "    return wp.max(1.5 * w_down, params.w_up + 0.5 * w_down)",
      "    return wp.max(1.5 * w_down, params.w_up + 0.4 * w_down)",
      [f"{PLUGINS}::test_strategies_keep_within_their_top_speed"],
      "Eq. 3's declared top speed is below its afternoon rise: the budgets would drop pairs"),
    M("budget-ignores-the-strategy", "warp_dvm/step_kernel.py",
      "            speed += top_speed(positions[i][3], strategy_of(strategies, s))",
      "            speed += 0.0",
      [f"{FORCES}::test_neighbour_lists_hold_exactly_the_pairs_within_reach"],
      "the displacement budgets leave out the strategy's speed"),
    M("plugin-check-counts-arguments-only", "warp_dvm/plugin_checks.py",
      "if len(declared) != len(passed) or not all(_accepts(t, p) for (_, t), p in zip(declared, passed)):",
      "if len(declared) != len(passed):",
      [f"{PLUGIN_CHECKS}::test_each_mistake_is_one_line_naming_the_plugin"],
      "a plug-in's Warp function of the right arity and the wrong types loads, to fail as the kernels compile"),
    M("failed-store-left-running", "warp_dvm/runner.py",
      "            store.mark_failed(failure_line(err))",
      "            pass",
      [f"{PLUGIN_CHECKS}::test_a_failure_after_the_store_is_made_marks_it_failed_with_its_line"],
      "a run that fails once its store is made leaves it running"),
    M("every-replica-in-the-first-set", "warp_dvm/variants.py",
      "            return replicas.classes[c].parameter_set",
      "            return 0",
      [f"{PLUGINS}::test_replicas_of_their_own_parameters_equal_their_solo_runs"],
      "a batch of several parameter sets runs every replica with the first set's light and strategy"),
    M("user-strategy-ignored", "warp_dvm/step_kernel.py",
      "        return velocity(z, w_down, light_at(z, day, env), sp)",
      "        return 0.0 * velocity(z, w_down, light_at(z, day, env), sp)",
      [f"{PLUGINS}::test_user_strategy_and_force_run_in_a_simulation"],
      "the strategy plug-in is compiled in but its velocity never reaches the step"),
    # ------------------------------------------------------------------ background flows
    M("flow-vorticity-without-half", "warp_dvm/flows/base.py",
      "    return 0.5 * wp.cross(vorticity, p)",
      "    return wp.cross(vorticity, p)",
      [f"{FLOW}::test_orientation_in_a_linear_flow_follows_jeffery",
       f"{FLOW}::test_gyrotactic_swimmer_in_shear_settles_at_the_pedley_kessler_tilt"],
      "the flow turns p at the vorticity omega, not omega / 2"),
    M("flow-strain-sign", "warp_dvm/flows/base.py",
      "    return shape_factor * (ep - wp.dot(p, ep) * p)",
      "    return shape_factor * (wp.dot(p, ep) * p - ep)",
      [f"{FLOW}::test_orientation_in_a_linear_flow_follows_jeffery"],
      "the strain rate turns elongated swimmers away from its stretching axis"),
    M("flow-velocity-not-added", "warp_dvm/variants.py",
      "        return velocity + here.velocity",
      "        return velocity + 0.0 * here.velocity",
      [f"{FLOW}::test_uniform_current_translates_the_swarm_exactly"],
      "the flow turns swimmers but never carries them"),
    M("flow-time-in-steps", "warp_dvm/flows/base.py",
      "    return wp.float32(wp.float64(step) * wp.float64(dt))",
      "    return wp.float32(step)",
      [f"{FLOW}::test_a_current_that_changes_in_time_carries_swimmers_by_its_integral"],
      "the flow is evaluated at t = step instead of step dt"),
    M("flow-shape-factor-of-replica-0", "warp_dvm/variants.py",
      "        return replicas.classes[c].shape_factor",
      "        return replicas.classes[0].shape_factor",
      [f"{FLOW}::test_replicas_of_their_own_shape_factor_equal_their_solo_runs"],
      "every replica of a batch takes the first replica's shape factor"),
    M("flow-grid-query-not-shifted", "warp_dvm/variants.py",
      "filed_at(wrap_into_box(p - shift, params.lx, params.ly), r, params)",
      "filed_at(p, r, params)",
      [f"{FLOW}::test_forces_stay_exact_between_list_builds_in_a_flow"],
      "an overflowed list's grid query looks from where the swimmer is, not from where it was in the lists' "
      "drifting frame: partners that the current carried away from their filed cells are missed"),
    M("flow-stop-test-local-frame", "warp_dvm/step_kernel.py",
      "            if out_of_budget(q, at_build, step, built_at, params):",
      "            if out_of_budget(q - (here.velocity - params.frame_velocity) * (float(step + 1 - built_at) * "
      "params.dt), at_build, step, built_at, params):",
      [f"{FLOW}::test_forces_stay_exact_between_list_builds_in_a_flow"],
      "the stop test measures each swimmer's displacement relative to the flow where it is, a frame "
      "of its own: two swimmers at different depths of a shear drift apart unseen"),
    M("flow-frame-at-rest", "warp_dvm/parameters.py",
      "    p.frame_velocity = wp.vec3(*(flow.bounds.frame_velocity if flow is not None else (0.0, 0.0, 0.0)))",
      "    p.frame_velocity = wp.vec3(0.0, 0.0, 0.0)",
      [f"{FLOW}::test_a_uniform_current_costs_no_list_rebuilds"],
      "the lists stay at rest in a uniform current, whose drift then uses up every budget"),
    M("gridded-half-cell-off", "warp_dvm/flows/gridded.py",
      "    g = wp.cw_mul(r - params.origin, params.inv_spacing)",
      "    g = wp.cw_mul(r - params.origin, params.inv_spacing) + wp.vec3(0.0, 0.0, 0.5)",
      [f"{FLOW}::test_gridded_flow_reproduces_the_shear_it_was_sampled_from"],
      "the gridded field is read half a cell deeper than it lies"),
    M("gridded-height-read-as-depth", "warp_dvm/flows/gridded.py",
      '    sign = 1.0 if positive == "down" else -1.0',
      "    sign = 1.0",
      [f"{FLOW}::test_gridded_flow_reproduces_the_shear_it_was_sampled_from"],
      "a file's height coordinate (positive up) is read as depth"),
    M("gridded-x-not-periodic", "warp_dvm/flows/gridded.py",
      "    i1 = periodic_index(i0 + 1, nx)",
      "    i1 = wp.min(i0 + 1, nx - 1)",
      [f"{FLOW}::test_gridded_flow_is_periodic_in_x_and_linear_in_time"],
      "the last cell in x holds the last node's value instead of joining it to the first"),
    M("taylor-green-gradient-sign", "warp_dvm/flows/analytic.py",
      "    grad[0, 2] = -u * kz * sx * sz",
      "    grad[0, 2] = u * kz * sx * sz",
      [f"{FLOW}::test_flows_keep_within_the_bounds_they_declare"],
      "the Taylor-Green cells' du_x/dz has the wrong sign, so their vorticity is wrong"),
    M("shear-layer-rate", "warp_dvm/flows/analytic.py",
      "    return shear * (1.0 - th * th)",
      "    return shear * (1.0 - th)",
      [f"{FLOW}::test_flows_keep_within_the_bounds_they_declare"],
      "the shear layer's du_x/dz is not the derivative of its u_x"),
    # ------------------------------------------------------------------ species
    M("species-class-ignores-species", "warp_dvm/variants.py",
      "            return r * params.n_species + species_of(swimmer - r * params.n_per_replica, "
      "replicas.species_start,",
      "            return r * params.n_species + 0 * species_of(swimmer - r * params.n_per_replica, "
      "replicas.species_start,",
      [f"{SPECIES}::test_each_species_moves_by_its_own_parameters"],
      "the step runs every swimmer with its replica's first species' parameters"),
    M("species-u0-of-the-config", "warp_dvm/variants.py",
      "            return replicas.classes[c].u0",
      "            return params.u0",
      [f"{SPECIES}::test_each_species_moves_by_its_own_parameters"],
      "every species swims at the config's u0, not its own"),
    M("species-phenotype-mean-of-the-first", "warp_dvm/initial_state.py",
      "        w_down = quantum[c] * float(wp.poisson(state, mean_w_down[c] / quantum[c]))",
      "        w_down = quantum[c] * float(wp.poisson(state, mean_w_down[r] / quantum[c]))",
      [f"{SPECIES}::test_each_species_moves_by_its_own_parameters"],
      "each species' Poisson phenotypes are drawn about the replica's first species' mean"),
    M("species-mixed-diameter-max", "warp_dvm/variants.py",
      "            return 0.5 * (sigma_i + replicas.classes[c].diameter)",
      "            return wp.max(sigma_i, replicas.classes[c].diameter)",
      [f"{SPECIES}::test_mixed_diameters_give_the_reference_forces"],
      "a pair of two diameters interacts at the larger, not at their mean"),
    M("species-lists-unit-cutoff", "warp_dvm/parameters.py",
      "    cutoff = plugins.cutoff * float(diameter.max())",
      "    cutoff = plugins.cutoff",
      [f"{SPECIES}::test_mixed_diameters_give_the_reference_forces"],
      "the neighbour lists and the grid reach only the unit diameter's cutoff: pairs of large swimmers "
      "within their own cutoff go unlisted"),
    M("species-placement-unit-diameter", "warp_dvm/initial_state.py",
      "            if wp.dot(d, d) < sigma * sigma:",
      "            if wp.dot(d, d) < 1.0:",
      [f"{SPECIES}::test_a_crowded_mixed_layer_keeps_its_forces_exact_and_its_swimmers_apart"],
      "the initial placement keeps swimmers sigma apart whatever their diameters"),
    M("species-tracks-not-per-species", "warp_dvm/observers.py",
      "            local = swimmer - r * params.n_per_replica - replicas.species_start[c - r * params.n_species]",
      "            local = swimmer - r * params.n_per_replica",
      [f"{SPECIES}::test_the_store_and_the_analysis_give_each_species_its_own"],
      "the tracks follow the replica's first swimmers, not each species' own"),
    M("species-kinds-dispatched-wrong", "warp_dvm/strategies/composite.py",
      "                if kind == wp.static(k):\n                    return own(z, w_down, light, p.head)",
      "                if kind != wp.static(k):\n                    return own(z, w_down, light, p.head)",
      [f"{SPECIES}::test_species_of_different_strategy_kinds_each_swim_by_their_own"],
      "species of two strategy kinds each swim by the other's"),
    M("species-not-shared-on-the-command-line", "warp_dvm/app.py",
      "    counts = shares(sw.n, [sp[\"n\"] for sp in species])",
      "    counts = [sp[\"n\"] for sp in species]",
      [f"{SPECIES}::test_two_species_runs_from_the_command_line_as_a_batched_sweep"],
      "a swarm.n given on the command line leaves the species' own counts as they were"),
    # ------------------------------------------------------------------ observers and analysis
    M("histogram-bin-off-by-one", "warp_dvm/observers.py",
      "                b = wp.min(int(p[2] * inv_bin_width), bins - 1)",
      "                b = wp.min(int(p[2] * inv_bin_width) + 1, bins - 1)",
      [f"{STORE}::test_stored_depths_are_the_centres_of_the_histogram_bins"],
      "each swimmer is counted in the depth bin below its own"),
    M("n-active-counts-exited", "warp_dvm/observers.py",
      "            inside = p[2] <= params.lz",
      "            inside = p[2] <= params.park_depth",
      [f"{DYNAMICS}::test_surface_is_never_crossed_and_counts_add_up"],
      "the observers count the swimmers that left through the bottom as still in the column"),
    M("histogram-run-count-not-reset", "warp_dvm/observers.py",
      "        run_bin = b\n        run_count = 0\n",
      "        run_bin = b\n",
      [f"{OBSERVERS}::test_frames_hold_the_histogram_counts_and_means_of_the_swimmers",
       f"{STORE}::test_stored_depths_are_the_centres_of_the_histogram_bins"],
      "a run of equal (class, bin) starts from the count of the run before it"),
    M("histogram-run-ignores-class", "warp_dvm/observers.py",
      "    if c != run_class or b != run_bin:",
      "    if b != run_bin:",
      [f"{OBSERVERS}::test_frames_hold_the_histogram_counts_and_means_of_the_swimmers",
       f"{SPECIES}::test_species_of_different_strategy_kinds_each_swim_by_their_own"],
      "a swimmer of another class in the same bin is counted in the class of the run before it"),
    M("histogram-last-run-dropped", "warp_dvm/observers.py",
      "        if run_count > 0:\n            wp.atomic_add(histogram, frame, run_class, run_bin, run_count)\n"
      "        if sum_count > 0:",
      "        if sum_count > 0:",
      [f"{OBSERVERS}::test_frames_hold_the_histogram_counts_and_means_of_the_swimmers",
       f"{STORE}::test_stored_depths_are_the_centres_of_the_histogram_bins"],
      "each observer thread's last run of equal (class, bin) never reaches the histogram"),
    M("histogram-not-cleared", "warp_dvm/observers.py",
      "        self.histogram.zero_()\n",
      "",
      [f"{OBSERVERS}::test_frames_hold_the_histogram_counts_and_means_of_the_swimmers",
       f"{STORE}::test_stored_depths_are_the_centres_of_the_histogram_bins"],
      "the device's histograms are not cleared once copied: a block's frames add to the block's before"),
    M("active-not-cleared", "warp_dvm/observers.py",
      "        self.active.zero_()\n",
      "",
      [f"{OBSERVERS}::test_frames_hold_the_histogram_counts_and_means_of_the_swimmers",
       f"{SPECIES}::test_each_species_moves_by_its_own_parameters"],
      "the active counts are not cleared once copied: a block's counts add to the block's before"),
    M("p-up-sign", "warp_dvm/observers.py",
      "    return sum_class, sum_count + 1, sum_up + wp.int64(wp.dot(UP, e) * UP_SCALE)",
      "    return sum_class, sum_count + 1, sum_up - wp.int64(wp.dot(UP, e) * UP_SCALE)",
      [f"{OBSERVERS}::test_frames_hold_the_histogram_counts_and_means_of_the_swimmers",
       f"{SPECIES}::test_each_species_moves_by_its_own_parameters"],
      "<up.p> sums down.p: swimmers pointing up read as pointing down"),
    M("p-up-last-run-dropped", "warp_dvm/observers.py",
      "            wp.atomic_add(active, frame, sum_class, sum_count)\n"
      "            wp.atomic_add(up_sum, frame, sum_class, sum_up)\n\n    _observers",
      "            wp.atomic_add(active, frame, sum_class, sum_count)\n\n    _observers",
      [f"{OBSERVERS}::test_frames_hold_the_histogram_counts_and_means_of_the_swimmers",
       f"{SPECIES}::test_each_species_moves_by_its_own_parameters"],
      "each observer thread's last run of one class adds its count but not its up.p"),
    M("p-up-mean-over-the-first-frame", "warp_dvm/observers.py",
      "up / np.maximum(active, 1)",
      "up / np.maximum(active[:1], 1)",
      [f"{OBSERVERS}::test_frames_hold_the_histogram_counts_and_means_of_the_swimmers"],
      "<up.p> is divided by the swimmers in the column at the block's first frame, not at its own"),
    M("frames-counts-axes-swapped", "warp_dvm/observers.py",
      "            counts=np.moveaxis(self.histogram.numpy()[:f], 0, 1).copy(),",
      "            counts=self.histogram.numpy()[:f].copy(),",
      [f"{OBSERVERS}::test_frames_hold_the_histogram_counts_and_means_of_the_swimmers",
       "tests/test_dataset.py::test_trajectory_view_of_a_batch"],
      "the histograms are handed on (frame, class, bin), not (class, frame, bin)"),
    M("z-star-axes-swapped", "warp_dvm/observers.py",
      "            z_star=self.z_star.numpy()[:f].T.astype(np.float64),",
      "            z_star=self.z_star.numpy()[:f].astype(np.float64),",
      [f"{OBSERVERS}::test_frames_hold_the_histogram_counts_and_means_of_the_swimmers",
       "tests/test_dataset.py::test_trajectory_view_of_a_batch"],
      "z_*(t) is handed on (frame, class), not (class, frame)"),
    M("z-star-of-the-first-set", "warp_dvm/observers.py",
      "day_state_at(step, params.dt, environments[replicas.classes[c].parameter_set]).z_star",
      "day_state_at(step, params.dt, environments[0]).z_star",
      [f"{OBSERVERS}::test_frames_hold_the_histogram_counts_and_means_of_the_swimmers",
       f"{SPECIES}::test_replicas_of_several_species_equal_their_solo_runs"],
      "every replica of a batch records the first parameter set's z_*(t)"),
    M("tracks-x-not-unwrapped", "warp_dvm/observers.py",
      "            track_position[frame, c, local] = wp.vec3(p[0] + float(img[0]) * params.lx,",
      "            track_position[frame, c, local] = wp.vec3(p[0],",
      [f"{OBSERVERS}::test_frames_hold_the_histogram_counts_and_means_of_the_swimmers"],
      "the tracks' x is the wrapped x, not unwrapped across the periodic sides"),
    M("tracks-exited-not-nan", "warp_dvm/observers.py",
      "        if inside:\n            img = swarm.image[i]",
      "        if True:\n            img = swarm.image[i]",
      [f"{OBSERVERS}::test_frames_hold_the_histogram_counts_and_means_of_the_swimmers"],
      "a tracked swimmer that left through the bottom keeps its position, not NaN"),
    M("tracks-w-is-the-phenotype", "warp_dvm/observers.py",
      "            w = strategy_velocity(p[2], p_w[3], day, env, strategy_of(strategies, s))",
      "            w = p_w[3]",
      [f"{OBSERVERS}::test_frames_hold_the_histogram_counts_and_means_of_the_swimmers",
       f"{SPECIES}::test_species_of_different_strategy_kinds_each_swim_by_their_own"],
      "the tracks' w is the swimmer's phenotype w_down, not its strategy velocity"),
    M("tracks-orientation-of-a-slot", "warp_dvm/observers.py",
      "        track_orientation[frame, c, local] = e",
      "        track_orientation[frame, c, local] = swarm.orientation[local]",
      [f"{OBSERVERS}::test_frames_hold_the_histogram_counts_and_means_of_the_swimmers",
       f"{RELIABILITY}::test_resume_after_a_crash_writes_what_the_uninterrupted_run_wrote"],
      "a track's orientation is that of the slot of its index, not of its swimmer"),
    M("tracks-day-of-the-first-class", "warp_dvm/observers.py",
      "        if c != day_class:",
      "        if day_class < 0:",
      [f"{OBSERVERS}::test_frames_hold_the_histogram_counts_and_means_of_the_swimmers",
       f"{SPECIES}::test_replicas_of_several_species_equal_their_solo_runs"],
      "an observer thread's tracks take the day of the first class it meets, another parameter set's"),
    M("organism-depth-counts-exited", "warp_dvm/observers.py",
      "    if in_window[c] != 0 and z <= params.lz:",
      "    if in_window[c] != 0:",
      [f"{OBSERVERS}::test_frames_hold_the_histogram_counts_and_means_of_the_swimmers",
       "tests/test_readings.py::test_organism_depths_match_the_positions_frame_by_frame"],
      "the organisms' depth sums go on adding the park depth of those that left"),
    M("organism-window-in-days", "warp_dvm/observers.py",
      "    return (-np.inf if a.window_start is None else a.window_start * tau_day,",
      "    return (-np.inf if a.window_start is None else a.window_start,",
      [f"{OBSERVERS}::test_frames_hold_the_histogram_counts_and_means_of_the_swimmers"],
      "the organisms' sums open their window at window_start tau_G, not window_start days"),
    M("organism-window-frames-off-by-one", "warp_dvm/observers.py",
      "        t = np.arange(0, step + 1, every) * self.dt",
      "        t = np.arange(0, step, every) * self.dt",
      [f"{OBSERVERS}::test_frames_hold_the_histogram_counts_and_means_of_the_swimmers",
       "tests/test_readings.py::test_organism_depths_match_the_positions_frame_by_frame"],
      "the window's frames, of which an organism's share in the column is taken, leave out the last"),
    M("c-h-over-the-column", "warp_dvm/observers.py",
      "        return self.counts / (lx * ly * lz / self.counts.shape[-1])",
      "        return self.counts / (lx * ly * lz)",
      [f"{OBSERVERS}::test_a_run_stores_its_frames_as_the_output_page_says",
       f"{STORE}::test_stored_depths_are_the_centres_of_the_histogram_bins"],
      "C_h is swimmers per bin over the column's volume, not the bin's"),
    M("analysis-window-open-start", "warp_dvm/analysis.py",
      "    return (time >= start) & (time < end)",
      "    return (time > start) & (time < end)",
      ["tests/test_analysis.py::test_depth_profile_averages_the_window_and_skips_unwritten_frames"],
      "the analysis window leaves out the frame at its start"),
    # ------------------------------------------------------------------ store and resume
    M("store-z-edges", "warp_dvm/store.py",
      '    make("z", (bins,), ["z"], "float64", np.nan, 0)[:] = 0.5 * (edges[1:] + edges[:-1])',
      '    make("z", (bins,), ["z"], "float64", np.nan, 0)[:] = edges[:-1]',
      [f"{STORE}::test_stored_depths_are_the_centres_of_the_histogram_bins"],
      "the stored depth coordinate is the bins' lower edges, not their centres"),
    M("frames-written-not-updated", "warp_dvm/store.py",
      "        self._commit(frames_written=first + n)",
      "        self._commit()",
      [f"{STORE}::test_stored_depths_are_the_centres_of_the_histogram_bins"],
      "writing frames does not move frames_written"),
    M("store-time-in-steps", "warp_dvm/store.py",
      '            "time": frames.step * config.run.dt,',
      '            "time": frames.step,',
      [f"{OBSERVERS}::test_a_run_stores_its_frames_as_the_output_page_says",
       f"{STORE_READS}::test_each_read_is_the_class_it_names"],
      "the stored time is the frame's step, not its time in tau_G"),
    M("store-frames-one-late", "warp_dvm/store.py",
      "        sl = slice(first, first + n)",
      "        sl = slice(first + 1, first + n + 1)",
      [f"{OBSERVERS}::test_a_run_stores_its_frames_as_the_output_page_says",
       f"{STORE}::test_stored_depths_are_the_centres_of_the_histogram_bins"],
      "frame k is written where frame k + 1 belongs"),
    M("store-species-replica-order", "warp_dvm/store.py",
      "value.reshape(value.shape[0] // n_species, n_species, *value.shape[1:])",
      "value.reshape(n_species, value.shape[0] // n_species, *value.shape[1:])",
      [f"{OBSERVERS}::test_a_run_stores_its_frames_as_the_output_page_says",
       "tests/test_dataset.py::test_a_swarm_of_species_goes_to_netcdf"],
      "the class axis of several species is split as (species, replica), not (replica, species): the "
      "classes' frames go to each other's places, or fail to fit them"),
    M("store-c-h-units", "warp_dvm/store.py",
      '"C_h": {"long_name": "horizontally averaged concentration of swimmers", "units": "sigma-3"}',
      '"C_h": {"long_name": "horizontally averaged concentration of swimmers", "units": "sigma-2"}',
      [f"{OBSERVERS}::test_a_run_stores_its_frames_as_the_output_page_says",
       "tests/test_dataset.py::test_the_store_as_written_carries_cf_attributes"],
      "C_h says it is per sigma^2"),
    M("store-track-w-units", "warp_dvm/store.py",
      '"units": "sigma tau_G-1"}',
      '"units": "sigma tau_G"}',
      [f"{OBSERVERS}::test_a_run_stores_its_frames_as_the_output_page_says",
       "tests/test_dataset.py::test_open_run_writes_netcdf_and_its_attributes_come_back"],
      "the tracks' w says it is in sigma tau_G"),
    M("store-track-axes-named-wrong", "warp_dvm/store.py",
      'lead_dims + ["time", "track", "xyz"]',
      'lead_dims + ["time", "xyz", "track"]',
      [f"{OBSERVERS}::test_a_run_stores_its_frames_as_the_output_page_says",
       f"{STORE_READS}::test_each_read_is_the_class_it_names"],
      "the tracks' position and orientation name their track axis xyz and their xyz axis track"),
    M("store-depth-positive-up", "warp_dvm/store.py",
      '"units": "sigma", "positive": "down",\n          "axis": "Z"',
      '"units": "sigma", "positive": "up",\n          "axis": "Z"',
      [f"{OBSERVERS}::test_a_run_stores_its_frames_as_the_output_page_says",
       "tests/test_dataset.py::test_the_store_as_written_carries_cf_attributes"],
      "the depth coordinate says it is positive up"),
    M("reads-tracks-fields-swapped", "warp_dvm/store_reads.py",
      'for name in ("position", "orientation", "w")',
      'for name in ("orientation", "position", "w")',
      [f"{OBSERVERS}::test_a_run_stores_its_frames_as_the_output_page_says",
       f"{STORE_READS}::test_each_read_is_the_class_it_names"],
      "the tracks' read gives the orientation as the position and the position as the orientation"),
    M("reads-z-are-the-edges", "warp_dvm/store_reads.py",
      '        return np.asarray(self.group["z"][...])',
      '        return np.asarray(self.group["z_edges"][...])[:-1]',
      [f"{OBSERVERS}::test_a_run_stores_its_frames_as_the_output_page_says",
       f"{STORE_READS}::test_each_read_is_the_class_it_names"],
      "the read of z gives the bins' lower edges, not their centres"),
    M("writer-last-partial-chunk-dropped", "warp_dvm/writers.py",
      "            if len(frames):\n                self.store.write_frames(frames, self.config)",
      "            if len(frames) >= self.store.frames_per_chunk:\n"
      "                self.store.write_frames(frames, self.config)",
      [f"{OBSERVERS}::test_a_run_stores_its_frames_as_the_output_page_says",
       "tests/test_readings.py::test_run_records_the_organisms_and_summarises_by_them"],
      "the frames' writer writes whole chunks only: a run's last, partial chunk of frames is dropped"),
    M("checkpoint-before-its-frames", "warp_dvm/writers.py",
      '        self.frames.flush(int(state["step"]))\n',
      "",
      [f"{OBSERVERS}::test_a_run_stores_its_frames_as_the_output_page_says",
       f"{SPECIES}::test_the_store_and_the_analysis_give_each_species_its_own"],
      "a checkpoint is written without the frames buffered before it (the run's last frames among them)"),
    M("checkpoint-always-slot-a", "warp_dvm/store_checkpoints.py",
      '        slot = "b" if last == "a" else "a"\n',
      '        slot = "a"\n',
      [f"{STORE}::test_checkpoints_alternate_slots_and_a_write_that_dies_keeps_the_last"],
      "every checkpoint overwrites slot a, the only complete one"),
    M("checkpoint-pointer-first", "warp_dvm/store_checkpoints.py",
      '        slot = "b" if last == "a" else "a"\n',
      '        slot = "b" if last == "a" else "a"\n'
      '        from .store_files import _json_attrs\n'
      '        self.group.attrs.update(_json_attrs({"checkpoint": slot, **attrs}))\n',
      [f"{STORE}::test_checkpoints_alternate_slots_and_a_write_that_dies_keeps_the_last"],
      "the pointer names the new slot before the slot is written"),
    M("checkpoint-orientation-not-restored", "warp_dvm/simulation.py",
      "        d.swarm.orientation.assign(state.orientation)",
      "        pass",
      [f"{RELIABILITY}::test_resume_after_a_crash_writes_what_the_uninterrupted_run_wrote"],
      "a resume leaves the orientations unset instead of loading the checkpoint's"),
    M("resume-one-frame-late", "warp_dvm/resume.py",
      "                state, written = checkpoint\n",
      "                state, written = checkpoint\n                state[\"step\"] += config.output.every\n",
      [f"{RELIABILITY}::test_sigkill_before_and_after_checkpoints_then_resume"],
      "a resume continues one output interval after its checkpoint, from the checkpoint's state"),
    M("lock-dead-holder-held", "warp_dvm/lock.py",
      "        if not _alive(pid):\n",
      "        if False:\n",
      [f"{CLUSTER}::test_a_lock_of_this_host_is_held_while_its_process_lives"],
      "the lock of a crashed run on this host is never stale: its folder can be resumed by no one"),
    M("lock-pid-reuse-unseen", "warp_dvm/lock.py",
      "        if holder.get(\"process_start\") and started and started != holder[\"process_start\"]:\n",
      "        if False:\n",
      [f"{CLUSTER}::test_a_lock_of_this_host_is_held_while_its_process_lives"],
      "a lock whose pid now names another process is taken as held"),
    M("lock-heartbeat-age-inverted", "warp_dvm/lock.py",
      "    if now - beat > stale_seconds:\n",
      "    if now - beat < stale_seconds:\n",
      [f"{CLUSTER}::test_a_lock_of_another_host_is_held_until_its_heartbeat_is_old"],
      "a lock of another host is taken over while its heartbeat is fresh, and held once it is old"),
    M("lock-takeover-unseen", "warp_dvm/lock.py",
      "            if holder and holder.get(\"token\") != self.record[\"token\"]:\n",
      "            if False:\n",
      [f"{CLUSTER}::test_a_run_whose_lock_is_taken_over_stops_without_writing"],
      "a run whose lock was taken over goes on writing beside the run that took it"),
    M("requeued-job-lock-held", "warp_dvm/lock.py",
      "    if job is not None and holder.get(\"job\") == job:\n",
      "    if False:\n",
      [f"{CLUSTER}::test_a_lock_of_this_host_is_held_while_its_process_lives"],
      "a requeued cluster job finds its own earlier run's lock held and cannot resume"),
    M("requeue-not-handed-over", "warp_dvm/exits.py",
      "            hand_over(self.signum)\n",
      "            pass\n",
      [f"{CLUSTER}::test_time_limit_signals_requeue_plain_runs_and_batched_parts_which_finish_bit_for_bit"],
      "the time-limit signal checkpoints but never reaches submitit's handler, so the job is not requeued"),
    M("night-velocity-over-the-whole-swarm", "warp_dvm/scorecard/measures.py",
      "    v = -(depth[k + 1] - depth[k]) / (t[k + 1] - t[k]) / np.where(inside > 0, inside, np.nan)\n",
      "    v = -(depth[k + 1] - depth[k]) / (t[k + 1] - t[k])\n",
      [f"{SCORECARD}::test_mean_vertical_velocity_from_displacements"],
      "the scorecard's night-time <w> averages over every swimmer, those that left the column too"),
]


class StaleMutation(RuntimeError):
    """A mutation whose old text is not in its file exactly once."""


def check(mutation: Mutation, root: Path = ROOT) -> str:
    """The file's text, after checking that the mutation applies to it exactly once."""
    path = root / mutation.file
    if not path.is_file():
        raise StaleMutation(f"{mutation.name}: {mutation.file} does not exist")
    text = path.read_text()
    count = text.count(mutation.old)
    if count != 1:
        raise StaleMutation(f"{mutation.name}: its old text is found {count} times in {mutation.file}, not once:\n"
                            + "".join(f"    | {line}\n" for line in mutation.old.splitlines()))
    return text


def project_files() -> list[str]:
    """The project's files as git sees them: tracked, and untracked ones not ignored."""
    out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout
    return [name for name in out.split("\0") if name and (ROOT / name).is_file()]


def scratch_copy(files: list[str]) -> Path:
    scratch = Path(tempfile.mkdtemp(prefix="warp_dvm_mutant_"))
    for name in files:
        target = scratch / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, target)
    return scratch


def deselection(exclude: tuple[str, ...]) -> list[str]:
    """pytest's ``-k`` that leaves out the tests of these names (every parametrization of each)."""
    return ["-k", " and ".join(f"not {name}" for name in exclude)] if exclude else []


def run_tests(scratch: Path, tests: tuple[str, ...], timeout: float, first_failure: bool,
              exclude: tuple[str, ...] = ()) -> tuple[int, str, float]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(scratch), os.environ.get("PYTHONPATH", "")]).rstrip(
        os.pathsep), "PYTHONDONTWRITEBYTECODE": "1", "PYTHONWARNINGS": "ignore"}
    cmd = [sys.executable, "-m", "pytest", "-q", "-rf", "-p", "no:cacheprovider", "-p", "no:warnings",
           *(["-x"] if first_failure else []), *deselection(exclude), *tests]
    began = time.monotonic()
    try:
        res = subprocess.run(cmd, cwd=scratch, env=env, capture_output=True, text=True, timeout=timeout)
        return res.returncode, res.stdout + res.stderr, time.monotonic() - began
    except subprocess.TimeoutExpired as err:
        out = (err.stdout or b"").decode() if isinstance(err.stdout, bytes) else (err.stdout or "")
        return -1, out + f"\n(timed out after {timeout:g} s)", time.monotonic() - began


FAILED = re.compile(r"^(?:FAILED|ERROR) (\S+)", re.MULTILINE)


def imported_from(scratch: Path) -> str:
    env = {**os.environ, "PYTHONPATH": str(scratch)}
    return subprocess.run([sys.executable, "-c", "import warp_dvm; print(warp_dvm.__file__)"], cwd=scratch, env=env,
                          capture_output=True, text=True, check=True).stdout.strip()


#: The page that shows the last whole table, and the lines between which ``--write-docs`` writes it.
DOCS = ROOT / "docs" / "testing.md"
TABLE_BEGIN = "<!-- the mutation table: written by python scripts/mutants.py --write-docs -->"
TABLE_END = "<!-- end of the mutation table -->"


def commit_described() -> str:
    """HEAD's short hash, and whether the files that ran differ from it (the docs page aside)."""
    def git(*a):
        return subprocess.run(["git", *a], cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()

    changed = [line for line in git("status", "--porcelain").splitlines()
               if not line.endswith(str(DOCS.relative_to(ROOT))) and not line.endswith(".venv")]
    return git("rev-parse", "--short", "HEAD") + (" with changes not yet committed" if changed else "")


def table(rows, exclude: tuple[str, ...], baseline: tuple[int, float] | None, total: float, commit: str) -> str:
    """The run's report in Markdown: what ran and what was left out, the table, the count."""
    missed = [r[0] for r in rows if r[2] != "yes"]
    left_out = (", ".join(f"`{name}`" for name in exclude) if exclude else "nothing")
    ran = (f"the baseline (the {baseline[0]} test selections on the unmutated copy) passed in {baseline[1]:.0f} s, "
           if baseline else "no baseline, ")
    lines = [f"Commit {commit}, {os.cpu_count()} CPU cores, one mutation at a time: {ran}then the "
             f"{len(rows)} mutations took {total:.0f} s. Left out of every selection: {left_out}.", "",
             "| mutation | file | caught | by | seconds |", "|---|---|---|---|---|"]
    lines += [f"| {name} | `{file}` | {caught} | `{by}` | {seconds:.0f} |" for name, file, caught, by, seconds in rows]
    lines += ["", f"{len(rows) - len(missed)} of {len(rows)} caught"
              + (f"; not caught: {', '.join(missed)}." if missed else ".")]
    return "\n".join(lines) + "\n"


def write_docs(text: str, page: Path = DOCS) -> None:
    """Put ``text`` between the table's marks in ``page``, in place of what was there."""
    doc = page.read_text()
    if doc.count(TABLE_BEGIN) != 1 or doc.count(TABLE_END) != 1:
        raise SystemExit(f"{page.relative_to(ROOT)} must hold the table's marks once each:\n{TABLE_BEGIN}\n{TABLE_END}")
    head, rest = doc.split(TABLE_BEGIN)
    _, tail = rest.split(TABLE_END)
    page.write_text(f"{head}{TABLE_BEGIN}\n{text}{TABLE_END}{tail}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", action="append", metavar="NAME", help="run only this mutation (repeatable)")
    parser.add_argument("--list", action="store_true", help="list the mutations, their tests and whether each applies")
    parser.add_argument("--no-baseline", action="store_true",
                        help="skip the run of the selected tests on the unmutated copy")
    parser.add_argument("--exclude", default=",".join(GOLDEN), metavar="NAMES",
                        help="tests to leave out of every selection, by name, comma-separated (default: the golden "
                             "digests, " + ", ".join(GOLDEN) + "; '' leaves out none)")
    parser.add_argument("--tests", action="append", metavar="SELECTION",
                        help="run each mutation against this pytest selection (repeatable; a file, a folder, a node "
                             "id) instead of its own tests: what else in the suite catches it")
    parser.add_argument("--write-docs", action="store_true",
                        help=f"write the table into {DOCS.relative_to(ROOT)} (a run of every mutation, its own tests)")
    parser.add_argument("--timeout", type=float, default=900.0, help="seconds allowed to one pytest run")
    args = parser.parse_args(argv)
    exclude = tuple(name.strip() for name in args.exclude.split(",") if name.strip())

    names = [m.name for m in MUTATIONS]
    assert len(set(names)) == len(names), "two mutations share a name"
    chosen = MUTATIONS
    if args.only:
        unknown = [n for n in args.only if n not in names]
        if unknown:
            parser.error(f"no mutation named {', '.join(unknown)} (see --list)")
        chosen = [m for m in MUTATIONS if m.name in args.only]
    if args.write_docs and (args.only or args.tests):
        parser.error("--write-docs writes the table of every mutation against its own tests: "
                     "not with --only or --tests")

    def selection(m: Mutation) -> tuple[str, ...]:
        return tuple(args.tests) if args.tests else m.tests

    stale = []
    for m in chosen:
        try:
            check(m)
        except StaleMutation as err:
            stale.append(str(err))
    if args.list:
        width = max(len(m.name) for m in chosen)
        for m in chosen:
            mark = "STALE" if any(s.startswith(m.name + ":") for s in stale) else "ok"
            print(f"{m.name:<{width}}  {mark:<5}  {m.file}: {m.bug}")
            for t in selection(m):
                print(f"{'':<{width}}         {t}")
        if exclude:
            print(f"left out of every selection: {', '.join(exclude)}")
        return 2 if stale else 0
    if stale:
        print("mutations that no longer apply (re-target their old text):", file=sys.stderr)
        for s in stale:
            print(s, file=sys.stderr)
        return 2

    files = project_files()
    commit = commit_described()  # what the scratch copies are copies of
    began = time.monotonic()
    baseline = None
    if exclude:
        print(f"left out of every selection: {', '.join(exclude)}", flush=True)
    if not args.no_baseline:
        scratch = scratch_copy(files)
        try:
            where = imported_from(scratch)
            if not where.startswith(str(scratch)):
                print(f"the scratch copy is not what Python imports ({where}): is warp_dvm installed "
                      f"otherwise than editable?", file=sys.stderr)
                return 2
            tests = tuple(dict.fromkeys(t for m in chosen for t in selection(m)))
            print(f"baseline: {len(tests)} test selections on the unmutated copy ...", flush=True)
            rc, out, seconds = run_tests(scratch, tests, args.timeout, first_failure=False, exclude=exclude)
        finally:
            shutil.rmtree(scratch, ignore_errors=True)
        if rc != 0:
            print(out[-4000:], file=sys.stderr)
            print(f"the selected tests fail on the unmutated code (pytest exit {rc}): fix them first",
                  file=sys.stderr)
            return 2
        baseline = (len(tests), seconds)
        print(f"baseline passed in {seconds:.0f} s", flush=True)

    rows = []
    mutations_began = time.monotonic()
    for m in chosen:
        scratch = scratch_copy(files)
        try:
            text = check(m, scratch)
            (scratch / m.file).write_text(text.replace(m.old, m.new))
            print(f"{m.name}: {m.bug} ...\n    runs {' '.join(selection(m))}", flush=True)
            rc, out, seconds = run_tests(scratch, selection(m), args.timeout, first_failure=True, exclude=exclude)
        finally:
            shutil.rmtree(scratch, ignore_errors=True)
        if rc == 1:
            found = FAILED.search(out)
            caught, by = "yes", found.group(1) if found else "(a failure)"
        elif rc == 0:
            caught, by = "NO", "-"
        else:  # collection error, unknown node id, nothing left to run, timeout: the selection itself is wrong
            caught, by = "ERROR", f"pytest exit {rc}"
            print(out[-3000:], file=sys.stderr)
        rows.append((m.name, m.file, caught, by, seconds))
        print(f"    {caught} {by} ({seconds:.0f} s)", flush=True)

    report = table(rows, exclude, baseline, time.monotonic() - mutations_began, commit)
    print(f"\n{report}")
    print(f"({time.monotonic() - began:.0f} s in all)")
    if args.write_docs:
        write_docs(report)
        print(f"written into {DOCS.relative_to(ROOT)}")
    return 1 if any(r[2] != "yes" for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
