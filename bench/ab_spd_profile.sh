#!/bin/sh
# Before/after comparison of an SPD kernel change in one run: alternates two builds of the
# spd_profile bench (A, B) for ROUNDS rounds and prints each measurement and the ratio of
# the medians. Build A from the old commit and B from the new one, e.g.
#   git stash; cargo build --release -p shared-intent-bench --bin spd_profile
#   cp target/release/spd_profile /tmp/spd_a; git stash pop; cargo build ... ; cp ... /tmp/spd_b
#   bench/ab_spd_profile.sh /tmp/spd_a /tmp/spd_b 6
set -eu
a=${1:?usage: ab_spd_profile.sh BIN_A BIN_B [ROUNDS]}
b=${2:?usage: ab_spd_profile.sh BIN_A BIN_B [ROUNDS]}
rounds=${3:-6}
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
out=$(mktemp)
i=0
while [ "$i" -lt "$rounds" ]; do
  for side in A B; do
    if [ "$side" = A ]; then bin=$a; else bin=$b; fi
    m=$("$bin" --seconds 1.5 | sed -n 's/.*median \([0-9.]*\) µs.*/\1/p')
    echo "$side $m" | tee -a "$out"
  done
  i=$((i + 1))
done
med() { grep "^$1 " "$out" | cut -d' ' -f2 | sort -n | awk '{v[NR]=$1} END {print v[int((NR+1)/2)]}'; }
ma=$(med A); mb=$(med B)
echo "median A $ma µs, median B $mb µs, B/A = $(awk "BEGIN {printf \"%.3f\", $mb/$ma}")"
rm -f "$out"
