#!/usr/bin/env bash
# Mutation score of the kernel, the classifier and Table 1 (cosmic-ray). Not run in CI: slow.
#
#   scripts/mutation.sh [TARGET ...]      TARGET: classify table model integrate lyapunov forces
#                                          (default: all of them)
#   SAMPLE=40 SEED=1 scripts/mutation.sh classify    a reproducible sample of 40 mutants
#
# Each target is mutated in a scratch copy of the working tree (the tree itself is never
# touched), and every mutant runs only the fast tests that concern that module, stopping at
# the first failure. numba's on-disk cache does not notice a change in another file that a
# kernel inlines (model.rhs inside integrate's kernels), so kernel mutants get an empty
# NUMBA_CACHE_DIR each and recompile (~20-40 s a mutant); the pure-Python targets share one.
# Results: $WORK/<target>.sqlite and a summary (killed/total, survivors with their diff).
set -euo pipefail
REPO=$(cd "$(dirname "$0")/.." && pwd)
PY=${PY:-$REPO/.venv/bin/python}
BIN=$(dirname "$PY")
WORK=${WORK:-$(mktemp -d -t rotorpipe-mutation.XXXXXX)}
SAMPLE=${SAMPLE:-0}
SEED=${SEED:-20261214}
TIMEOUT=${TIMEOUT:-300}
TARGETS=("$@")
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=(classify table model integrate lyapunov forces)

declare -A MODULE=(
  [classify]=rotorkernel/classify.py [table]=pipeline/report/table.py [model]=rotorkernel/model.py
  [integrate]=rotorkernel/integrate.py [lyapunov]=rotorkernel/lyapunov.py [forces]=rotorkernel/forces.py
)
declare -A TESTS=(
  [classify]="tests/rotorkernel/test_classify.py tests/rotorkernel/test_classify_properties.py tests/rotorkernel/test_classify_edges.py"
  [table]="tests/pipeline/test_table.py tests/pipeline/test_table_edges.py tests/pipeline/test_properties.py::test_periodic_intervals_equal_a_naive_scan"
  [model]="tests/rotorkernel/test_dimensional.py tests/rotorkernel/test_reference.py tests/rotorkernel/test_steady_state.py"
  [integrate]="tests/rotorkernel/test_reference.py tests/rotorkernel/test_sweep.py tests/rotorkernel/test_anchors.py::test_lyapunov_equals_contraction_rate_of_a_periodic_point tests/rotorkernel/test_anchors.py::test_lyapunov_estimate_does_not_shift_the_section tests/rotorkernel/test_anchors.py::test_lyapunov_without_transient_starts_the_companion_at_d0"
  [lyapunov]="tests/rotorkernel/test_lyapunov.py"
  [forces]="tests/rotorkernel/test_steady_state.py"
)
declare -A FRESH_CACHE=([model]=1 [integrate]=1 [lyapunov]=1)

for t in "${TARGETS[@]}"; do
  [ -n "${MODULE[$t]:-}" ] || { echo "error: unknown target '$t' (allowed: ${!MODULE[*]})" >&2; exit 2; }
done

for t in "${TARGETS[@]}"; do
  tree="$WORK/tree-$t"
  rm -rf "$tree" && mkdir -p "$tree"
  (cd "$REPO" && git ls-files -co --exclude-standard -z | xargs -0 cp --parents -t "$tree")
  runner="$WORK/test-$t.sh"
  {
    echo '#!/usr/bin/env bash'
    echo "cd '$tree'"
    if [ -n "${FRESH_CACHE[$t]:-}" ]; then
      echo 'cache=$(mktemp -d); trap "rm -rf $cache" EXIT'
    else
      echo "cache='$WORK/numba-cache'"
    fi
    echo "PYTHONPATH='$tree' NUMBA_CACHE_DIR=\$cache '$PY' -m pytest -x -q -p no:cacheprovider ${TESTS[$t]} >/dev/null 2>&1"
  } > "$runner"
  cat > "$WORK/$t.toml" <<TOML
[cosmic-ray]
module-path = "${MODULE[$t]}"
timeout = $TIMEOUT
excluded-modules = []
test-command = "bash $runner"

[cosmic-ray.distributor]
name = "local"
TOML
  (cd "$tree" && bash "$runner") || { echo "error: the tests of '$t' fail before any mutation" >&2; exit 1; }
  (cd "$tree" && "$BIN/cosmic-ray" init "$WORK/$t.toml" "$WORK/$t.sqlite")
  "$PY" "$REPO/scripts/mutation_session.py" sample "$WORK/$t.sqlite" "$SAMPLE" "$SEED"
  (cd "$tree" && "$BIN/cosmic-ray" exec "$WORK/$t.toml" "$WORK/$t.sqlite")
  "$PY" "$REPO/scripts/mutation_session.py" summary "$WORK/$t.sqlite" | tee "$WORK/$t.summary"
done
echo "sessions and summaries in $WORK"
