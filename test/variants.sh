#!/usr/bin/env bash
# The whole suite (the heavy cases too) once per variant of the floating-point paths, each in its
# own random test order: what a second processor would change, checked on this one.
#   usage: [PYTEST_ARGS=...] test/variants.sh PYTHON SEED [VARIANT ...]   (default: every variant)
# order     random order alone
# numba     numba compiling for a generic x86-64 (no AVX), from a fresh cache
# numpy     numpy without its AVX2 / AVX-512 kernels (SSE baseline only)
# openblas  OpenBLAS's Sandybridge kernels (AVX without FMA)
# Each variant runs in a private network namespace, like `make test`, and prints its time.
set -uo pipefail
python=$1 seed=$2
shift 2
variants=("$@")
((${#variants[@]})) || variants=(order numba numpy openblas)
read -r -a extra <<< "${PYTEST_ARGS:-}"  # further pytest arguments, e.g. a test file
failed=()
for variant in "${variants[@]}"; do
  case $variant in
    order) env=() ;;
    numba) env=(NUMBA_CPU_NAME=generic "NUMBA_CACHE_DIR=$(mktemp -d)") ;;
    numpy) env=("NPY_DISABLE_CPU_FEATURES=X86_V3 X86_V4 AVX512_ICL AVX512_SPR") ;;
    openblas) env=(OPENBLAS_CORETYPE=Sandybridge) ;;
    *) echo "unknown variant '$variant' (known: order numba numpy openblas)" >&2; exit 2 ;;
  esac
  echo "== variant $variant: ${env[*]:-(environment unchanged)}; random order, seed $seed"
  started=$SECONDS
  unshare -n env "${env[@]}" bash -c 'ip link set lo up && exec "$@"' bash \
    "$python" -m pytest -p randomly --randomly-seed="$seed" -q "${extra[@]}" \
    || failed+=("$variant")
  echo "== variant $variant took $((SECONDS - started)) s"
done
if ((${#failed[@]})); then
  echo "variants that failed: ${failed[*]}"
  exit 1
fi
echo "every variant passed: ${variants[*]}"
