# Sourced by tools/run.sh and tools/test.sh: make sure .venv/ exists, matches
# requirements.lock, and is active.  Creates it on first use (plain venv + pip,
# no conda); reuses it afterwards; rebuilds it when the lock file changes.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$repo/.venv"
lock="$repo/requirements.lock"
want="$(sha256sum "$lock" | cut -d' ' -f1)"
have="$(cat "$venv/.lock-sha256" 2>/dev/null || true)"
if [[ ! -x "$venv/bin/python" || "$want" != "$have" ]]; then
    py="${PYTHON:-python3.11}"
    command -v "$py" >/dev/null 2>&1 || py=python3
    "$py" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' || {
        echo "uastpr needs Python 3.11 (found $("$py" --version 2>&1)); set PYTHON=/path/to/python3.11" >&2
        exit 1
    }
    echo "[uastpr] creating $venv from requirements.lock (first run only)" >&2
    rm -rf "$venv"
    "$py" -m venv "$venv"
    # pip's "Location ... is ignored" chatter from local mirrors is filtered; errors are kept.
    "$venv/bin/python" -m pip install --quiet --require-hashes --no-deps -r "$lock" 2>&1 \
        | { grep -v "^WARNING: Location '.*' is ignored" || true; }
    [[ ${PIPESTATUS[0]} -eq 0 ]] || { echo "[uastpr] pip install failed" >&2; exit 1; }
    # The package itself is used in place (src layout) through a .pth file, so no
    # build backend has to be fetched outside the lock.
    site="$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
    echo "$repo/src" > "$site/uastpr.pth"
    echo "$want" > "$venv/.lock-sha256"
fi
export PATH="$venv/bin:$PATH"
export VIRTUAL_ENV="$venv"
