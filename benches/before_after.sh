#!/usr/bin/env bash
# Before/after timing of the line and yarn benchmarks, back to back on one core:
#   flock /tmp/fibermech-timing.lock benches/before_after.sh BEFORE_BINARY AFTER_BINARY [ROUNDS]
# Prints the load average before each run, the bench output and wall time / peak memory.
set -u
before=$1
after=$2
rounds=${3:-2}
export RAYON_NUM_THREADS=1
for round in $(seq "$rounds"); do
  for which in before after; do
    bin=$before
    [ "$which" = after ] && bin=$after
    echo "## round $round $which, load $(cut -d' ' -f1-3 /proc/loadavg)"
    /usr/bin/time -f "wall %e s, max RSS %M kB" "$bin" bench line --fibers 100 --segments 1000 --json
    /usr/bin/time -f "wall %e s, max RSS %M kB" "$bin" bench yarn --fibers 7 --segments 500 --strain 0.001
    /usr/bin/time -f "wall %e s, max RSS %M kB" "$bin" bench yarn --fibers 19 --segments 200 --strain 0.001
  done
done
for which in before after; do
  bin=$before
  [ "$which" = after ] && bin=$after
  for args in "line --fibers 2 --segments 200" "yarn --fibers 7 --segments 50 --strain 0.001"; do
    valgrind --tool=callgrind --callgrind-out-file=/dev/null "$bin" bench $args 2>&1 >/dev/null |
      grep -o "Collected : [0-9]*" | sed "s|^|callgrind $which bench $args: |"
  done
done
