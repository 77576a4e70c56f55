"""Which store a run writes into: a new one, or the one it goes on with.

A run folder that holds a store is resumed (``run.resume=true``, or by the cluster job that
wrote it before it was requeued) only if the store can go on bit for bit: its format is one
this version resumes, its config differs from the run's only in keys that change no result
(:func:`warp_dvm.config.first_difference`), and it was last written by this warp_dvm and Warp
(unless ``run.allow_version_change``). It is then cut back to its last checkpoint, the files of
writes that a kill cut short removed; otherwise it is replaced only with ``run.overwrite``.

These decisions are apart from the run's loop (:mod:`warp_dvm.runner`) because they read and
check a store, once, before the simulation exists, and each of their refusals is one line
that names the key to set.
"""

from __future__ import annotations

import logging
from pathlib import Path

from .cluster import job_identity
from .config import Config, first_difference
from .store import FORMAT_VERSION, RESUMABLE_FORMATS, STORE_NAME, RunStore, StoreError
from .version import __version__

log = logging.getLogger("warp_dvm")


def _check_resumable(store: RunStore, config: Config) -> None:
    attrs = store.attrs
    if attrs.get("format_version") not in RESUMABLE_FORMATS:
        raise StoreError(f"{store.path}: store format {attrs.get('format_version')} cannot be resumed by "
                         f"format {FORMAT_VERSION} (warp_dvm {attrs.get('warp_dvm_version')})")
    diff = first_difference(attrs["config"], config.to_dict())
    if diff is not None:
        key, old, new = diff
        raise StoreError(f"{key}: the store was made with {old!r}, not {new!r}; a changed config cannot resume "
                         f"(use run.overwrite=true)")


def _versions(record: dict) -> tuple:
    return record.get("warp_dvm_version"), record.get("warp_version")


def _check_versions(store: RunStore, config: Config) -> None:
    """A resume goes on bit for bit only with the warp_dvm and Warp that wrote the checkpoint
    (another Warp may compile the kernels otherwise; another warp_dvm may step otherwise)."""
    import warp

    writers = store.writers
    last = writers[-1] if writers else store.attrs
    old_dvm, old_warp = _versions(last)
    if old_dvm == __version__ and old_warp in (None, warp.__version__):  # None: a store from before the records
        return
    was = f"warp_dvm {old_dvm} with warp-lang {old_warp or 'unrecorded'}"
    now = f"warp_dvm {__version__} with warp-lang {warp.__version__}"
    if not config.run.allow_version_change:
        raise StoreError(f"run.allow_version_change: {store.path} was last written by {was}, this is {now}: "
                         f"the resumed run would not equal an uninterrupted one bit for bit; set "
                         f"run.allow_version_change=true to resume it anyway")
    log.warning("%s was last written by %s; resuming with %s (run.allow_version_change)", store.path, was, now)


def prepare_store(config: Config, run_dir: Path, replicas=None,
                  attrs: dict | None = None) -> tuple[RunStore, dict | None, int, bool]:
    """Make the store (with the further attributes ``attrs``), or reopen it to resume. Returns
    (store, checkpoint state or None, frames written, whether the store is already complete).

    A store written before by this process's own cluster job (a job requeued after its time
    limit, a preemption or a node failure) is resumed as with ``run.resume=true``."""
    path = run_dir / STORE_NAME
    if path.exists():
        try:
            old = RunStore.open(path, mode="r+")
            status = old.status
        except StoreError:
            old, status = None, "unreadable"
        job = job_identity()
        requeued = old is not None and job is not None and (
            old.attrs.get("job") == job or any(w.get("job") == job for w in old.writers))
        if requeued and not config.run.resume:
            log.info("%s was written by this job (%s) before it was requeued: resuming it", path, job)
        if (config.run.resume or requeued) and old is not None and status == "complete":
            _check_resumable(old, config)
            log.info("%s is complete: redoing its analysis", path)
            return old, None, old.frames_written, True
        if (config.run.resume or requeued) and old is not None:
            _check_resumable(old, config)
            _check_versions(old, config)
            old.remove_partial_files()
            checkpoint = old.read_checkpoint()
            if checkpoint is not None:
                state, written = checkpoint
                log.info("resuming %s from step %d (%d frames kept)", path, state["step"], written)
            else:
                # killed before its first checkpoint: the same config from step 0 writes the same
                # frames again, bit for bit, so starting over loses nothing (a requeued job resumes).
                # The store is kept, not made anew, so a kill now still leaves it resumable.
                state, written = None, 0
                log.info("no checkpoint in %s: starting over from step 0 (%d frames written again)", path,
                         old.frames_written)
            old.truncate(written)
            old.mark_running()
            return old, state, written, False
        elif not config.run.overwrite:
            resumable = status not in ("complete", "unreadable") and not config.run.resume
            raise StoreError(f"run.overwrite: {path} exists (status {status}); set run.overwrite=true to "
                             f"replace it" + (" or run.resume=true to continue it" if resumable else ""))
    store = RunStore.create(path, config, replicas=replicas,
                            attrs={"scale": config.run.scale, "job": job_identity(), **(attrs or {})})
    return store, None, 0, False
