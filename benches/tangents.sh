#!/usr/bin/env bash
# The tangent benchmark as docs/tangents.md reports it: every row of `benches/tangents.rs` in its
# own process, under a stated glibc allocator regime, because rows sharing a process disturb each
# other through the allocator's state (whether a large array gets fresh zero pages or reused ones
# changes a 1M-triangle run by up to 2x).
#
#   benches/tangents.sh reuse [SIZES]   freed memory is kept and reused (a long-running pipeline):
#                                       glibc.malloc.mmap_max=0, trim_threshold 16 GiB
#   benches/tangents.sh fresh [SIZES]   every large array is a new mapping, first-touch faulted
#                                       (a one-shot import): glibc.malloc.mmap_threshold=131072
#   benches/tangents.sh default [SIZES] glibc's own dynamic thresholds
#
# SIZES is a comma list of 100k, 1M, 4M (default all three). Prints one line per row: the row and
# criterion's [low median high].
set -euo pipefail
cd "$(dirname "$0")/.."
regime=${1:-reuse}
sizes=${2:-100k,1M,4M}
case $regime in
  reuse) tunables=glibc.malloc.mmap_max=0:glibc.malloc.trim_threshold=17179869184 ;;
  fresh) tunables=glibc.malloc.mmap_threshold=131072 ;;
  default) tunables= ;;
  *) echo "usage: $0 reuse|fresh|default [100k,1M,4M]" >&2; exit 2 ;;
esac
cargo build --release --bench tangents >&2
bin=$(ls -t target/release/deps/tangents-* | grep -v '\.d$' | head -1)
echo "# $regime, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores, $(uptime | sed 's/.*load/load/')"
rows="lengyel lengyel_1t lengyel_owned lengyel_owned_1t lengyel_v1 lengyel_plain_f32 lengyel_plain_f32_owned
      mikktspace mikktspace_1t mikktspace_bevy"
for size in ${sizes//,/ }; do
  for row in $rows; do
    # bevy_mikktspace takes about 7 s per iteration at 4M.
    [[ $size == 4M && $row == mikktspace_bevy ]] && continue
    only=()
    [[ $row == lengyel* ]] && only=(RELIEF_BENCH_LENGYEL_ONLY=1)
    env GLIBC_TUNABLES=$tunables "${only[@]}" RELIEF_BENCH_SIZES=$size \
      "$bin" --bench "^tangents_$size/$row\$" --warm-up-time 1 --measurement-time 3 2>&1 |
      grep -A1 -E "^tangents_$size/$row( |$)" | grep 'time:' | grep -o '\[.*\]' | sed "s|^|$size $row |"
  done
done
