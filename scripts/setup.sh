#!/usr/bin/env bash
# Set up calib on Debian 12 (run as root): Debian's YADE, system libraries for the PDF
# report, poppler-utils for the report tests, and the project's virtual environment at
# .venv/ (so .venv/bin/calib is the CLI), at the versions of constraints.txt. Safe to run again.
set -euo pipefail
cd "$(dirname "$0")/.."

need_apt=()
command -v yade >/dev/null 2>&1 || need_apt+=(yade)
command -v pdftoppm >/dev/null 2>&1 || need_apt+=(poppler-utils)
dpkg -s libpango-1.0-0 >/dev/null 2>&1 || need_apt+=(libpango-1.0-0 libpangoft2-1.0-0 fonts-dejavu-core)
dpkg -s libharfbuzz-subset0 >/dev/null 2>&1 || need_apt+=(libharfbuzz-subset0)
python3 -c "import venv, ensurepip" >/dev/null 2>&1 || need_apt+=(python3-venv)
command -v git >/dev/null 2>&1 || need_apt+=(git)
if [ ${#need_apt[@]} -gt 0 ]; then
    echo "setup: installing Debian packages: ${need_apt[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq "${need_apt[@]}" >/dev/null
fi
yade --version | head -n 1

if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -c constraints.txt -e ".[test]"
.venv/bin/calib --version
