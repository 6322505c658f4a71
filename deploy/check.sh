#!/usr/bin/env bash
# Checks what can be checked of deploy/ without a cluster (slurm-e2e.sh runs
# the Slurm path on a real one-node Slurm): the shell syntax
# of the Slurm scripts (bash -n, and shellcheck when installed), and that the
# Kubernetes manifests parse as YAML and describe a sharded bake: an Indexed
# Job whose pods run `ivg bake --shard auto/N` with N = completions, the
# index variable JOB_COMPLETION_INDEX and an image, and a merge Job on the
# same image and volume that merges the shard folder the bake writes.
set -euo pipefail
cd "$(dirname "$0")"

status=0
for f in slurm/*.sh slurm/*.sbatch check.sh bench-shards.sh args.sh slurm-e2e.sh; do
    if bash -n "$f"; then
        echo "bash -n $f: ok"
    else
        status=1
    fi
done
if command -v shellcheck >/dev/null 2>&1; then
    shellcheck -x slurm/*.sh slurm/*.sbatch check.sh bench-shards.sh args.sh slurm-e2e.sh && echo "shellcheck: ok" || status=1
else
    echo "shellcheck not installed: skipping it (bash -n ran)"
fi
for f in slurm/*.sh slurm/*.sbatch; do
    [[ -x $f ]] || { echo "$f is not executable"; status=1; }
done
# shellcheck disable=SC2016 # the literal text of the script is meant
grep -q -- '--shard "auto/$n"' slurm/bake-shard.sbatch || { echo "bake-shard.sbatch: no --shard auto/N"; status=1; }
grep -q -- '--dependency="afterok:' slurm/submit.sh || { echo "submit.sh: the merge does not wait for the array"; status=1; }

if python3 -c 'import yaml' 2>/dev/null; then
    python3 - kubernetes/bake-job.yaml kubernetes/merge-job.yaml kubernetes/pvc.yaml <<'PY' || status=1
import sys, yaml

def load(path):
    with open(path) as f:
        docs = [d for d in yaml.safe_load_all(f) if d is not None]
    assert len(docs) == 1, f"{path}: expected one document, found {len(docs)}"
    return docs[0]

bake, merge, pvc = (load(p) for p in sys.argv[1:4])
def pod(job):
    return job["spec"]["template"]["spec"]
def container(job):
    cs = pod(job)["containers"]
    assert len(cs) == 1, "one container per pod"
    return cs[0]

assert bake["kind"] == "Job" and bake["apiVersion"] == "batch/v1", "bake-job.yaml: not a batch/v1 Job"
spec = bake["spec"]
assert spec["completionMode"] == "Indexed", "bake-job.yaml: completionMode must be Indexed"
c = container(bake)
assert c.get("image"), "bake-job.yaml: no image"
args = [str(a) for a in c["args"]]
assert args[0] == "bake", f"bake-job.yaml: runs {args[0]}, not bake"
shard = args[args.index("--shard") + 1]
assert shard.startswith("auto/"), f"bake-job.yaml: --shard {shard}, expected auto/N"
n = int(shard.split("/")[1])
assert spec["completions"] == n, f"bake-job.yaml: completions {spec['completions']} but --shard {shard}"
assert spec.get("parallelism", n) <= n, "bake-job.yaml: parallelism above N"
assert "--resume" in args, "bake-job.yaml: pods must --resume after a restart"
env = {e["name"] for e in c.get("env", [])}
assert "JOB_COMPLETION_INDEX" in env, "bake-job.yaml: JOB_COMPLETION_INDEX not named"
shards_dir = args[args.index("-o") + 1]

assert merge["kind"] == "Job", "merge-job.yaml: not a Job"
m = container(merge)
margs = [str(a) for a in m["args"]]
assert margs[0] == "merge" and shards_dir in margs, f"merge-job.yaml: does not merge {shards_dir}"
assert m["image"] == c["image"], "merge-job.yaml: another image than the bake"
claims = lambda job: {v["persistentVolumeClaim"]["claimName"] for v in pod(job)["volumes"]}
assert claims(bake) == claims(merge) == {pvc["metadata"]["name"]}, "the jobs and pvc.yaml name different volumes"
assert "ReadWriteMany" in pvc["spec"]["accessModes"], "pvc.yaml: every pod writes: ReadWriteMany"
print(f"kubernetes: ok (Indexed Job of {n} shards on {c['image']}, merge of {shards_dir})")
PY
else
    echo "python3 with PyYAML not available: skipping the Kubernetes manifest check"
    # CI installs PyYAML: a check it skips there would pass without checking.
    if [ -n "${CI:-}" ]; then status=1; fi
fi

# The manifests against the Kubernetes API's own schemas, offline (the
# kubernetes-validate package ships them), strictly: an unknown or
# misspelt field is an error, as the API server would refuse it.
if command -v kubernetes-validate >/dev/null 2>&1; then
    kubernetes-validate --strict --kubernetes-version "${KUBERNETES_VERSION:-1.37.0}" \
        kubernetes/bake-job.yaml kubernetes/merge-job.yaml kubernetes/pvc.yaml || status=1
else
    echo "kubernetes-validate not installed: skipping the schema check (pip install kubernetes-validate)"
    # CI installs it: a check it skips there would pass without checking.
    if [ -n "${CI:-}" ]; then status=1; fi
fi

grep -q 'cargo build --release --locked -p ivg-cli' Containerfile || { echo "Containerfile: does not build ivg"; status=1; }
grep -q 'ENTRYPOINT \["ivg"\]' Containerfile || { echo "Containerfile: ivg is not the entry point"; status=1; }
exit "$status"
