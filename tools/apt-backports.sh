#!/bin/sh
# Add Debian's <codename>-backports suite to apt, from the archive this
# machine already uses: the URI of its existing '<codename>' source, as apt
# itself reads it (deb822 .sources or one-line sources.list), so a machine
# behind a local mirror stays on its mirror. Does nothing when the suite is
# already configured (idempotent).
#
# usage: tools/apt-backports.sh [--print] [-o apt::option=value ...]
#   --print  write nothing, print the source that would be added
#   -o ...   passed to apt-get (tests point Dir::Etc::* at a fake config)
set -eu

print_only=""
if [ "${1:-}" = "--print" ]; then print_only=1; shift; fi
codename="${REPARTO_APT_CODENAME:-$(. /etc/os-release && echo "$VERSION_CODENAME")}"
target="${REPARTO_APT_SOURCE_FILE:-/etc/apt/sources.list.d/reparto-backports.sources}"

targets=$(apt-get indextargets --no-release-info "$@" --format '$(TARGET_OF) $(RELEASE) $(REPO_URI)')
if printf '%s\n' "$targets" | grep -q "^deb $codename-backports "; then
  echo "apt: $codename-backports is already configured"
  exit 0
fi
uri=$(printf '%s\n' "$targets" | awk -v suite="$codename" '$1 == "deb" && $2 == suite { print $3; exit }')
if [ -z "$uri" ]; then
  echo "apt: no '$codename' source to take the archive's URI from; add $codename-backports yourself" >&2
  exit 1
fi
source="Types: deb
URIs: $uri
Suites: $codename-backports
Components: main"
if [ -n "$print_only" ]; then
  printf '%s\n' "$source"
else
  printf '# added by Reparto (tools/apt-backports.sh), from the %s source\n%s\n' "$codename" "$source" > "$target"
  echo "apt: added $codename-backports from $uri ($target)"
fi
