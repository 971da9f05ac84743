# Shared set-up of ./run and ./test (sourced, not run): a virtual environment
# with this package installed, created or refreshed only when needed.
#
#   AUV_VENV   the environment's folder (default .venv; CI uses .venv-ci)
#   PYTHON     the interpreter that creates it (default python3, >= 3.11)
#
# The package is installed editable (pip install -e), so a change to the
# source needs no reinstall; a change to pyproject.toml or to the extras
# asked for does (the stamp file records both).

AUV_VENV="${AUV_VENV:-.venv}"
case "$AUV_VENV" in /*) ;; *) AUV_VENV="$PWD/$AUV_VENV" ;; esac  # sourced after cd to the repository
PYTHON="${PYTHON:-python3}"

auv_say() { printf '%s\n' "$*" >&2; }

auv_ensure_venv() {  # auv_ensure_venv EXTRAS   (e.g. "" or "test,dask")
    local extras="$1" spec="." stamp hash have_hash="" have_extras="" all
    if ! command -v "$PYTHON" >/dev/null 2>&1; then
        auv_say "error: $PYTHON not found: install Python >= 3.11 (Debian: apt-get install python3 python3-venv)"
        exit 2
    fi
    if ! "$PYTHON" -c 'import sys; sys.exit(sys.version_info < (3, 11))'; then
        auv_say "error: $PYTHON is Python $("$PYTHON" -c 'import sys; print(sys.version.split()[0])'); auv-mujoco needs >= 3.11 (set PYTHON=python3.11 or newer)"
        exit 2
    fi
    if [ ! -x "$AUV_VENV/bin/python" ]; then
        auv_say "creating the virtual environment $AUV_VENV"
        if ! "$PYTHON" -m venv "$AUV_VENV"; then
            auv_say "error: '$PYTHON -m venv' failed (Debian: apt-get install python3-venv)"
            exit 2
        fi
    fi
    stamp="$AUV_VENV/.auv-mujoco-installed"    # "<pyproject hash> <extras installed>"
    hash="$(sha256sum pyproject.toml | cut -c1-16)"
    if [ -f "$stamp" ]; then read -r have_hash have_extras < "$stamp" || true; fi
    # install the union of the extras asked for now and those installed before (./run after ./test keeps them)
    all="$(printf '%s\n' ${have_extras//,/ } ${extras//,/ } | grep -E '^[A-Za-z0-9_-]+$' | sort -u | paste -sd, - || true)"
    if [ ! -x "$AUV_VENV/bin/auv-track" ] || [ "${have_hash:-}" != "$hash" ] || [ "$all" != "${have_extras:-}" ]; then
        [ -n "$all" ] && spec=".[$all]"
        auv_say "installing auv-mujoco ($spec, editable) into $AUV_VENV"
        "$AUV_VENV/bin/python" -m pip install -q --disable-pip-version-check -e "$spec"
        printf '%s %s\n' "$hash" "$all" > "$stamp"
    fi
}

# Debian packages for headless rendering (Mesa EGL, OSMesa fallback) and a
# virtual display for the viewer test (Xvfb).  Installed only where missing.
AUV_SYSTEM_PACKAGES="libegl1 libegl-mesa0 libgl1-mesa-dri libgles2 libosmesa6 xvfb"

auv_ensure_system_packages() {
    local missing="" pkg sudo=""
    command -v dpkg-query >/dev/null 2>&1 || { auv_say "note: not a Debian system; install EGL/OSMesa and Xvfb yourself"; return 0; }
    for pkg in $AUV_SYSTEM_PACKAGES; do
        dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing="$missing $pkg"
    done
    [ -z "$missing" ] && return 0
    if [ "$(id -u)" != 0 ]; then
        if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
            sudo="sudo"
        else
            auv_say "warning: missing Debian packages:$missing (run: sudo apt-get install -y$missing); rendering and viewer tests will skip or fail"
            return 0
        fi
    fi
    auv_say "installing Debian packages:$missing"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq $missing >/dev/null
}
