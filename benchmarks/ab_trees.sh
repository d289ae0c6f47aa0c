#!/usr/bin/env bash
# Before/after timings of two checkouts in one run, the trees alternating (machine noise hits
# both alike): bench_modulation / bench_guidance / bench_qp (--quick) and bench_filter_batch.
#
#   bash benchmarks/ab_trees.sh BEFORE_DIR AFTER_DIR OUT_DIR
#   python benchmarks/ab_table.py OUT_DIR        # medians before / after and their ratio
#
# Each checkout needs its compiled extension built (python setup.py build_ext --inplace).
set -u
before=$1; after=$2; out=$3
mkdir -p "$out"
for round in 1 2; do
  for name in modulation guidance filter_batch qp; do
    [ "$name" = qp ] && [ "$round" = 2 ] && continue    # the QP benchmark is the long one
    for tree in before after; do
      dir=$before; [ "$tree" = after ] && dir=$after
      quick=--quick; [ "$name" = filter_batch ] && quick=
      start=$(date +%s)
      (cd "$dir" && PYTHONPATH="$dir" python "benchmarks/bench_$name.py" $quick \
          --out "$out/${tree}_${name}_${round}.json" > "$out/${tree}_${name}_${round}.log" 2>&1)
      echo "$tree $name round $round: exit $? in $(( $(date +%s) - start )) s," \
           "load $(cut -d' ' -f1 /proc/loadavg)"
    done
  done
done
