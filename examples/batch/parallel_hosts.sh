#!/usr/bin/env bash
# GNU parallel across hosts: one `uvbrush batch --shard I/K` per slot, every host writing into one
# shared folder (NFS or similar) that holds the dataset too. Re-running resumes.
#   bash examples/batch/parallel_hosts.sh /shared/meshes /shared/gim host1,host2,host3
set -euo pipefail
data=${1:?dataset folder or manifest}
out=${2:?output folder}
hosts=${3:-:}   # ":" is this machine only
K=$(( $(tr ',' '\n' <<< "$hosts" | wc -l) * 2 ))   # two shards per host
seq 0 $((K - 1)) | parallel --sshlogin "$hosts" -j 2 --halt never \
  uvbrush batch "$data" --out "$out" --shard {}/"$K" --jobs 1 --resume --quiet
