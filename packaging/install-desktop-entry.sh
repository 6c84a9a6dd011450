#!/usr/bin/env bash
# Register this toonrig bundle with the Linux desktop (application menu, icon, "Open with").
#
#   ./install-desktop-entry.sh            install for this user (no root needed)
#   ./install-desktop-entry.sh --print    only print the .desktop entry for this folder
#   ./install-desktop-entry.sh --uninstall
#
# Lives in the bundle folder next to the toonrig executable; run it again after moving the
# folder. Installs $XDG_DATA_HOME/applications/toonrig.desktop (default ~/.local/share) and the
# icon under $XDG_DATA_HOME/icons/hicolor/.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
EXE="$HERE/toonrig"
RES="$HERE/_internal/toonrig/resources"
DATA="${XDG_DATA_HOME:-$HOME/.local/share}"
APPS="$DATA/applications"
ICONS="$DATA/icons/hicolor"

[[ -x "$EXE" ]] || { echo "install-desktop-entry.sh: no toonrig executable in $HERE" >&2; exit 1; }
[[ -f "$RES/toonrig.desktop" ]] || { echo "install-desktop-entry.sh: $RES/toonrig.desktop missing" >&2; exit 1; }

# Desktop Entry spec: an Exec path with spaces is double-quoted, with " ` $ \ escaped.
quoted_exe="\"$(printf '%s' "$EXE" | sed -e 's/[\\"`$]/\\\\&/g')\""

entry() {  # $1: value for Icon=
    sed -e "s|^Exec=.*|Exec=$quoted_exe %F|" -e "s|^Icon=.*|Icon=$1|" "$RES/toonrig.desktop"
    printf 'TryExec=%s\n' "$EXE"
}

case "${1:-}" in
    --print)
        entry "$RES/icons/toonrig.png"
        ;;
    --uninstall)
        rm -f "$APPS/toonrig.desktop" "$ICONS/256x256/apps/toonrig.png" \
              "$ICONS/scalable/apps/toonrig.svg"
        command -v update-desktop-database >/dev/null && update-desktop-database "$APPS" || true
        echo "removed the toonrig desktop entry"
        ;;
    "")
        mkdir -p "$APPS" "$ICONS/256x256/apps" "$ICONS/scalable/apps"
        cp "$RES/icons/toonrig.png" "$ICONS/256x256/apps/toonrig.png"
        cp "$RES/icons/toonrig.svg" "$ICONS/scalable/apps/toonrig.svg"
        entry toonrig > "$APPS/toonrig.desktop.tmp"
        mv "$APPS/toonrig.desktop.tmp" "$APPS/toonrig.desktop"
        command -v update-desktop-database >/dev/null && update-desktop-database "$APPS" || true
        command -v gtk-update-icon-cache >/dev/null && gtk-update-icon-cache -q -t "$ICONS" || true
        echo "installed $APPS/toonrig.desktop -> $EXE"
        ;;
    -h|--help)
        sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'
        ;;
    *)
        echo "install-desktop-entry.sh: unknown argument $1 (see --help)" >&2
        exit 2
        ;;
esac
