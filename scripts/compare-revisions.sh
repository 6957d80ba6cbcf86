#!/usr/bin/env bash
# Renders every built-in scene with every algorithm at two git revisions and
# compares the visibility hashes, to check that a refactoring changed no output.
#
#   scripts/compare-revisions.sh OLD_REV NEW_REV [WORKDIR]
#
# Each revision is checked out into WORKDIR/<sha> (a git worktree), built in
# Release, and run as `penumbra render SCENE --algo ALGO --frame F` on frame 0 and,
# for animated scenes, on the middle frame. The hash is stats.json's
# `visibility_hash`; an algorithm that rejects a scene (exit 2) is recorded as
# "rejected". Prints one table row per (scene, frame, algorithm) and exits 1 if any
# row differs. Tables are cached per commit in WORKDIR. Algorithm names come from the OLD revision's `penumbra algos`, so a
# renamed algorithm must keep its old name as an alias.
set -euo pipefail

if [ $# -lt 2 ]; then
  echo "usage: $0 OLD_REV NEW_REV [WORKDIR]" >&2
  exit 2
fi
repo=$(git -C "$(dirname "$0")/.." rev-parse --show-toplevel)
work=${3:-/tmp/penumbra-revisions}
mkdir -p "$work"

build_rev() {  # rev -> path of its penumbra binary (on stdout)
  local sha dir
  sha=$(git -C "$repo" rev-parse --short=12 "$1")
  dir="$work/$sha"
  if [ ! -d "$dir" ]; then git -C "$repo" worktree add --detach "$dir" "$sha" >&2; fi
  cmake -S "$dir" -B "$dir/build" -DCMAKE_BUILD_TYPE=Release -DPENUMBRA_BUILD_TESTS=OFF \
        -DPENUMBRA_BUILD_BENCH=OFF -DPENUMBRA_MESH_DIR="$repo/../shared/data/meshes" >&2
  cmake --build "$dir/build" -j2 --target penumbra >&2
  echo "$dir/build/app/penumbra"
}

hashes() {  # binary out.tsv algorithm-names
  local bin=$1 tsv=$2 algos=$3 tmp
  tmp=$(mktemp -d)
  : >"$tsv"
  local scenes
  scenes=$("$bin" scenes | awk '/^  /{print $1}')
  for s in $scenes; do
    local frames=1
    frames=$("$bin" render "$s" --algo hard --out "$tmp/probe" -q >/dev/null 2>&1 &&
             /usr/bin/python3 -c "import json,sys;print(json.load(open(sys.argv[1]))['scene']['frames'])" "$tmp/probe/stats.json")
    local list="0"
    if [ "$frames" -gt 1 ]; then list="0 $((frames / 2))"; fi
    for f in $list; do
      for a in $algos; do
        local h
        if "$bin" render "$s" --algo "$a" --frame "$f" --out "$tmp/r" -q 2>"$tmp/err"; then
          h=$(/usr/bin/python3 -c "import json,sys;print(json.load(open(sys.argv[1]))['visibility_hash'])" "$tmp/r/stats.json")
        else
          h="rejected(rc=$?)"
        fi
        printf '%s\t%s\t%s\t%s\n' "$s" "$f" "$a" "$h" | tee -a "$tsv" >&2
      done
    done
  done
  rm -rf "$tmp"
}

# Hash tables are cached per commit (WORKDIR/<sha>.tsv); a dirty tree is not a commit,
# so pass revisions that are committed.
table_for() {  # rev algorithm-names -> tsv path
  local sha tsv
  sha=$(git -C "$repo" rev-parse --short=12 "$1")
  tsv="$work/$sha.tsv"
  if [ ! -s "$tsv" ]; then
    local bin
    bin=$(build_rev "$1")
    hashes "$bin" "$tsv.part" "$2"
    mv "$tsv.part" "$tsv"
  fi
  echo "$tsv"
}
old_bin=$(build_rev "$1")
names=$("$old_bin" algos | grep -E '^[a-z]' | cut -d: -f1)
old_tsv=$(table_for "$1" "$names")
new_tsv=$(table_for "$2" "$names")

# The new revision may list more algorithms; compare the old revision's rows.
status=0
printf '| scene | frame | algorithm | %s | %s | same |\n|---|---|---|---|---|---|\n' "$1" "$2"
while IFS=$'\t' read -r s f a h; do
  n=$(awk -F'\t' -v s="$s" -v f="$f" -v a="$a" '$1==s && $2==f && $3==a {print $4}' "$new_tsv")
  same=yes
  if [ "$h" != "$n" ]; then same=NO; status=1; fi
  printf '| %s | %s | %s | `%s` | `%s` | %s |\n' "$s" "$f" "$a" "$h" "${n:-missing}" "$same"
done <"$old_tsv"
exit $status
