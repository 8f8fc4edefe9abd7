"""Runs an inhand study (`sweep`, `ablate`, `bench objects`) on a Ray cluster: one Ray task
per shard, each running the `inhand` binary with `--shard K/N` into its own directory, then
`inhand merge` of the parts into the whole study's outputs.

    python scripts/ray_shards.py --shards 8 --out runs/exp1-ray -- sweep --exp exp1 --runs 10

Everything after `--` is the study's command, without `--out`, `--shard` (this script adds
them) and `--jobs` (each shard runs its episodes `--jobs-per-shard` at a time, default 1:
one episode per core asked of Ray). The binary is `INHAND` (default: target/release/inhand
beside this script), and must exist at the same path on every node, with the same build, as
must any `--config` file the command names. `--address` connects to a running cluster (e.g.
`auto` on a cluster node); without it, Ray starts a local instance on this machine.
The parts go to OUT/shard-K-of-N on the nodes' shared file system (OUT must be shared), the
merged study to OUT.
"""

import argparse
import os
import pathlib
import subprocess
import sys

import ray

HERE = pathlib.Path(__file__).resolve().parent


@ray.remote
def run_shard(inhand, command, k, n, out, jobs):
    """One part of the study; returns (k, the part's directory, inhand's exit status, its stderr's tail)."""
    part = pathlib.Path(out) / f"shard-{k}-of-{n}"
    result = subprocess.run(
        [inhand, *command, "--shard", f"{k}/{n}", "--jobs", str(jobs), "--out", str(part)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    return k, str(part), result.returncode, result.stderr[-2000:]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--shards", type=int, required=True, help="N: the parts the study is split into")
    parser.add_argument("--out", required=True, help="where the parts and the merged study go (shared by the nodes)")
    parser.add_argument("--address", default=None, help="the Ray cluster to join (default: a local instance)")
    parser.add_argument("--jobs-per-shard", type=int, default=1, help="episodes a shard runs at once (its CPUs)")
    parser.add_argument("command", nargs=argparse.REMAINDER, help="-- then the study's inhand command")
    args = parser.parse_args(argv)
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command or args.shards < 1:
        parser.error("give --shards N ≥ 1 and the study's command after --")
    inhand = os.environ.get("INHAND", str(HERE.parent / "target" / "release" / "inhand"))
    out = pathlib.Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)

    ray.init(address=args.address, include_dashboard=False, log_to_driver=False)
    task = run_shard.options(num_cpus=args.jobs_per_shard)
    pending = [task.remote(inhand, command, k, args.shards, str(out), args.jobs_per_shard)
               for k in range(1, args.shards + 1)]
    parts, failed = [], []
    for k, part, status, stderr in ray.get(pending):
        (parts if status == 0 else failed).append((k, part, status, stderr))
    ray.shutdown()
    if failed:
        for k, part, status, stderr in failed:
            print(f"shard {k}/{args.shards} failed (exit {status}) in {part}: {stderr.strip().splitlines()[-1:]}",
                  file=sys.stderr)
        return 1
    merged = subprocess.run([inhand, "merge", *[p for _, p, _, _ in sorted(parts)], "--out", str(out)])
    return merged.returncode


if __name__ == "__main__":
    sys.exit(main())
