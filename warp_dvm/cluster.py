"""Runs under a cluster scheduler, through Hydra's submitit launchers.

submitit runs each job as ``python -m submitit.core._submit``, whose handler of the
preemption/time-limit signal (``SIGUSR2`` unless ``SUBMITIT_PREEMPT_SIGNAL`` says otherwise;
sent ``signal_delay_s`` before the time limit, and on preemption) asks the launcher to
checkpoint and requeues the job: the same job, with the same id and arguments, is started
again. Here that signal is taken like SIGTERM (stop at a step boundary, checkpoint), and only
then handed to submitit's handler; and a run that finds its store written by its own job id
resumes it, as ``run.resume=true`` would. A Slurm job requeued by Slurm itself (a node failure,
``--requeue`` on preemption) keeps its id too, and resumes the same way.
"""

from __future__ import annotations

import os
import signal
import socket


def under_submitit() -> bool:
    return bool(os.environ.get("SUBMITIT_EXECUTOR"))


def requeue_signal() -> int | None:
    """The signal submitit requeues on, when this process is a submitit job whose handler of it
    is installed; None otherwise."""
    if not under_submitit():
        return None
    sig = getattr(signal, "SIG" + os.environ.get("SUBMITIT_PREEMPT_SIGNAL", "USR2"), None)
    if sig is None or not callable(signal.getsignal(sig)):
        return None
    return int(sig)


def job_identity() -> str | None:
    """This process's cluster job and its task, the same for every requeue of one job:
    ``slurm:123_4/0`` (task 0 of array job 123's element 4), ``local:PID@HOST/0`` (submitit's
    local executor, whose job is named by the pid of its controller, which restarts it); None
    outside submitit and Slurm."""
    if under_submitit():
        try:
            import submitit

            env = submitit.JobEnvironment()
            job = f"{env.cluster}:{env.job_id}"
            if env.cluster == "local":  # a pid names a job on its host only
                job += f"@{socket.gethostname()}"
            return f"{job}/{env.global_rank}"
        except Exception:  # noqa: BLE001 - not a job after all: no identity
            return None
    if os.environ.get("SLURM_JOB_ID"):
        array = os.environ.get("SLURM_ARRAY_JOB_ID")
        task = os.environ.get("SLURM_ARRAY_TASK_ID")
        job = f"{array}_{task}" if array and task else os.environ["SLURM_JOB_ID"]
        return f"slurm:{job}/{os.environ.get('SLURM_PROCID', '0')}"
    return None


def hand_over(signum: int) -> None:
    """Call submitit's handler of ``signum`` now that the run has checkpointed: it requeues the
    job and exits (or raises, when the job has timed out too many times)."""
    handler = signal.getsignal(signum)
    if callable(handler):
        handler(signum, None)
