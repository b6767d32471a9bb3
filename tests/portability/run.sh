#!/bin/sh
# The whole suite on other numerical paths, each in a fresh clone of this repository's HEAD (committed
# work only), one after the other: `make portability`, or `tests/portability/run.sh nehalem nosimd fma`.
#   nehalem  OPENBLAS_CORETYPE=Nehalem: OpenBLAS's kernels for a CPU without AVX
#   nosimd   NPY_DISABLE_CPU_FEATURES = every SIMD target numpy dispatches to above its baseline
#            (AVX2, FMA3, AVX-512 …; the names depend on numpy's version, so they are read from numpy)
#   fma      the C loop built with -ffp-contract=fast -march=native (fused multiply-adds; checked with objdump)
# Logs and clones in ${PORTABILITY_DIR:-/tmp/gaitfix-portability}/<case>/; exit status: the number of failed cases.
set -u
source=$(git rev-parse --show-toplevel)
root=${PORTABILITY_DIR:-/tmp/gaitfix-portability}
failed=0
for case in ${*:-nehalem nosimd fma}; do
    dir=$root/$case
    rm -rf "$dir" && mkdir -p "$root" && git clone -q "$source" "$dir" || exit 2
    (
        set -e
        cd "$dir"
        case $case in
            nehalem) export OPENBLAS_CORETYPE=Nehalem ;;
            nosimd) ;;
            fma) sed -i 's/"-ffp-contract=off"/"-ffp-contract=fast", "-march=native"/' pyproject.toml
                 grep -q -- '-ffp-contract=fast' pyproject.toml ;;
            *) echo "unknown case $case (nehalem, nosimd, fma)" >&2; exit 2 ;;
        esac
        targets='import numpy._core._multiarray_umath as m; print(" ".join(m.__cpu_dispatch__))'
        if [ "$case" = nosimd ] && [ -x "$source/.venv/bin/python" ]; then  # set before the install too
            NPY_DISABLE_CPU_FEATURES=$("$source/.venv/bin/python" -c "$targets")
            export NPY_DISABLE_CPU_FEATURES
        fi
        make install
        if [ "$case" = nosimd ]; then
            NPY_DISABLE_CPU_FEATURES=$(NPY_DISABLE_CPU_FEATURES= .venv/bin/python -c "$targets")
            export NPY_DISABLE_CPU_FEATURES
            # numpy's own account (np.show_runtime): no SIMD target beyond the baseline found
            .venv/bin/python -c 'import numpy._core._multiarray_umath as m, sys
on = [k for k in m.__cpu_dispatch__ if m.__cpu_features__.get(k)]
print("numpy baseline:", *m.__cpu_baseline__, "| dispatch targets disabled:", *m.__cpu_dispatch__, "| still on:", *on or ["none"])
sys.exit(1 if on else 0)'
        fi
        if [ "$case" = fma ]; then
            so=$(ls gaitfix/compensation/loop/_loop*.so)
            fused=$(objdump -d "$so" | grep -c vfmadd || true)
            echo "$so: $fused vfmadd instructions"
            [ "$fused" -gt 0 ]
        fi
        echo "case $case: OPENBLAS_CORETYPE=${OPENBLAS_CORETYPE:-} NPY_DISABLE_CPU_FEATURES=${NPY_DISABLE_CPU_FEATURES:-}"
        make test
    ) > "$dir.log" 2>&1
    status=$?
    echo "$case: exit $status ($(tail -n 1 "$dir.log")) log $dir.log"
    [ $status -eq 0 ] || failed=$((failed + 1))
done
exit $failed
