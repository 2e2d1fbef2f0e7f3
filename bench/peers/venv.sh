# Sourced by the peer scripts: creates bench/peers/.venv if missing and installs the pinned
# peers ($requirements, default requirements.txt) into it; sets $venv.
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv"
if [[ ! -x "$venv/bin/python" ]]; then
    python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet --disable-pip-version-check -r "$here/${requirements:-requirements.txt}"
