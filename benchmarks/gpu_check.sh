#!/usr/bin/env bash
# Check and time the CUDA backend on a machine with an NVIDIA GPU (< 8 minutes).
#
#   benchmarks/gpu_check.sh [gpu_check.py options, e.g. --check-steps 2000 --seconds 2]
#
# Prints the card, checks CudaStepper against CpuStepper on a 401×201 strip,
# times 1024² and 4500×1500 in float64 and float32, measures the device-to-device
# copy bandwidth and appends a dated Markdown section to benchmarks/RESULTS_GPU.md.
# Environment: PYTHON (interpreter; default .venv/bin/python, else python3),
# GPU_CHECK_TIMEOUT (seconds for the Python part; default 450).
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

if [[ -n "${PYTHON:-}" ]]; then
    PY="$PYTHON"
elif [[ -x .venv/bin/python ]]; then
    PY=.venv/bin/python
else
    PY=python3
fi
LIMIT="${GPU_CHECK_TIMEOUT:-450}"

echo "== gpu_check $(date -u +%Y-%m-%dT%H:%M:%SZ) on $(hostname) =="
if command -v nvidia-smi >/dev/null 2>&1; then
    timeout 30 nvidia-smi --query-gpu=name,memory.total,driver_version,clocks.max.memory \
        --format=csv,noheader || echo "nvidia-smi: query failed (continuing)"
else
    echo "nvidia-smi: not found (continuing; numba-cuda decides)"
fi

if [[ -n "${NUMBA_ENABLE_CUDASIM:-}" && "${NUMBA_ENABLE_CUDASIM}" != "0" ]]; then
    echo "warning: NUMBA_ENABLE_CUDASIM is set: this runs the CPU simulator, not the GPU (use --tiny)" >&2
fi

if ! timeout 60 "$PY" -c "import dynfrac, numba, numba.cuda" 2>/dev/null; then
    echo "error: $PY cannot import dynfrac + numba-cuda (pip install -e '.[cuda]')" >&2
    exit 2
fi

# the Python part keeps its own budget (--budget, a little under the hard timeout)
rc=0
timeout --signal=TERM --kill-after=15 "$LIMIT" \
    "$PY" -u benchmarks/gpu_check.py --budget "$((LIMIT - 40))" "$@" || rc=$?
if [[ $rc -eq 124 ]]; then
    echo "error: gpu_check.py ran past ${LIMIT} s and was stopped" >&2
fi
exit "$rc"
