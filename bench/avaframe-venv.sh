# Sourced by the com1DFA comparison scripts: sets `avaframe_py` to the python of
# bench/.venv-avaframe, creating it with AvaFrame 2.1 (com1DFA) on first use.
# Not part of CI (it downloads AvaFrame and its dependencies from PyPI).
avaframe_venv="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/.venv-avaframe"
if [ ! -x "$avaframe_venv/bin/python" ]; then
  python3 -m venv "$avaframe_venv"
  "$avaframe_venv/bin/pip" install -q "avaframe==2.1"
fi
avaframe_py="$avaframe_venv/bin/python"
