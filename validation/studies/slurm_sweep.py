"""Run a dynfrac sweep on a SLURM cluster through dask-jobqueue (one GPU point per job).

    pip install dask-jobqueue            # not a dynfrac dependency
    python validation/studies/slurm_sweep.py --preset phase-diagram-paper --out /shared/sweeps/pd --jobs 8

Each SLURM job starts one Dask worker with one thread (= one point at a time) on a node with one GPU;
the points run with run.backend = "cuda". The sweep directory must be on a file system that the
login node and the compute nodes share (the results come back through the run directories).
Adjust queue / account / walltime / the GPU request to your site. Re-running the same command
continues the sweep: finished points are skipped and interrupted ones resume from their checkpoints.
"""
import argparse

from dask_jobqueue import SLURMCluster
from distributed import Client

from dynfrac.studies import load_sweep, open_results, run_sweep
from dynfrac.studies.figures import plot_study
from dynfrac.studies.presets import load_preset


def main():
    ap = argparse.ArgumentParser()
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--preset")
    src.add_argument("--sweep-file")
    ap.add_argument("--out", required=True)
    ap.add_argument("--jobs", type=int, default=4, help="SLURM jobs (= concurrent points)")
    ap.add_argument("--queue", default="gpu")
    ap.add_argument("--account", default=None)
    ap.add_argument("--walltime", default="24:00:00")
    a = ap.parse_args()
    spec = load_preset(a.preset) if a.preset else load_sweep(a.sweep_file)
    cluster = SLURMCluster(
        queue=a.queue, account=a.account, walltime=a.walltime,
        cores=1, processes=1, job_cpu=4, memory="32GB",   # one worker, one thread: one point at a time per
        job_extra_directives=["--gres=gpu:1"],            # job; SLURM books 4 CPUs and one GPU for it
        job_script_prologue=["module load cuda || true"],
    )
    cluster.scale(jobs=a.jobs)
    with Client(cluster) as client:
        print("dashboard:", client.dashboard_link)
        res = run_sweep(spec, a.out, executor="dask", client=client, backend="cuda")
    if spec.plot:
        plot_study(open_results(a.out), f"{a.out}/figure.png", spec.plot)
    print(res.counts, "->", res.table)
    cluster.close()


if __name__ == "__main__":
    main()
