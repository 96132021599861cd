#!/usr/bin/env bash
# Stages `make install` into scratch directories, once with the default paths
# and once moved (PREFIX, SYSCONFDIR, UNITDIR), and checks that the binary, the
# configuration and the systemd unit land where the unit expects them, that the
# manual pages and shell completions are installed and name every subcommand, and
# that a second install keeps an edited configuration.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${BIN:-target/debug/fibregrasp}
if [ ! -x "$bin" ]; then
  echo "install-check: $bin is not built (cargo build)" >&2
  exit 1
fi
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT

fail() {
  echo "install-check: $*" >&2
  exit 1
}

# check NAME PREFIX SYSCONFDIR UNITDIR
check() {
  local dest="$scratch/$1" prefix=$2 sysconf=$3 unitdir=$4
  make --no-print-directory -s install-files DESTDIR="$dest" PREFIX="$prefix" \
    SYSCONFDIR="$sysconf" UNITDIR="$unitdir" BIN="$bin" >/dev/null
  local unit="$dest$unitdir/fibregrasp.service"
  [ -f "$unit" ] || fail "$1: no unit at $unitdir/fibregrasp.service"
  local exe sub opt cfg rest
  read -r exe sub opt cfg rest <<<"$(sed -n 's/^ExecStart=//p' "$unit")"
  [ "$sub $opt" = "serve --config" ] && [ -z "$rest" ] ||
    fail "$1: unexpected ExecStart in the unit: $exe $sub $opt $cfg $rest"
  [ "$exe" = "$prefix/bin/fibregrasp" ] || fail "$1: the unit runs $exe, not $prefix/bin/fibregrasp"
  [ -x "$dest$exe" ] || fail "$1: the unit's binary $exe was not installed"
  "$dest$exe" --version | grep -q '^fibregrasp ' || fail "$1: $exe --version does not answer"
  [ "$cfg" = "$sysconf/fibregrasp/fibregrasp.toml" ] || fail "$1: the unit reads $cfg"
  cmp -s "$dest$cfg" config/fibregrasp.toml || fail "$1: $cfg is not config/fibregrasp.toml"
  local ro doc
  ro=$(sed -n 's/^ReadOnlyPaths=//p' "$unit")
  [ -d "$dest$ro" ] || fail "$1: the unit's ReadOnlyPaths $ro does not exist"
  doc=$(sed -n 's|^Documentation=file://||p' "$unit")
  [ -f "$dest$doc" ] || fail "$1: the unit's Documentation $doc does not exist"
  [ -f "$dest$prefix/share/fibregrasp/demo.toml" ] || fail "$1: no demo.toml"
  # The manual pages and completions, made from the binary's own command line:
  # each names every subcommand.
  local subcommands page script
  subcommands=$("$dest$exe" --help | sed -n '/^Commands:/,/^$/p' | awk 'NR>1 && $1 != "help" {print $1}')
  [ -n "$subcommands" ] || fail "$1: $exe --help lists no subcommands"
  for page in fibregrasp $(sed 's/^/fibregrasp-/' <<<"$subcommands"); do
    [ -s "$dest$prefix/share/man/man1/$page.1" ] || fail "$1: no manual page $page.1"
  done
  for script in bash-completion/completions/fibregrasp zsh/site-functions/_fibregrasp \
    fish/vendor_completions.d/fibregrasp.fish; do
    [ -s "$dest$prefix/share/$script" ] || fail "$1: no completions at share/$script"
    for sub in $subcommands; do
      grep -q -- "$sub" "$dest$prefix/share/$script" || fail "$1: share/$script lacks $sub"
    done
  done
  # The installed configuration chooses no source: the service must refuse to
  # start (exit 2, naming the key) rather than serve anything by default.
  local refused=0 said
  said=$(timeout 30 "$dest$exe" serve --config "$dest$cfg" --listen 127.0.0.1:0 2>&1 >/dev/null) ||
    refused=$?
  [ "$refused" = 2 ] || fail "$1: serve on the installed configuration exited $refused, not 2: $said"
  grep -q 'source.kind' <<<"$said" || fail "$1: the refusal does not name source.kind: $said"
  # Nothing in the unit still points at the default places when moved.
  if [ "$prefix" != /usr/local ] && grep -q '/usr/local' "$unit"; then
    fail "$1: the unit still names /usr/local"
  fi
  if [ "$sysconf" != /etc ] && grep -q '/etc/fibregrasp' "$unit"; then
    fail "$1: the unit still names /etc/fibregrasp"
  fi
  # A second install keeps the operator's configuration.
  echo '# edited on site' >>"$dest$cfg"
  make --no-print-directory -s install-files DESTDIR="$dest" PREFIX="$prefix" \
    SYSCONFDIR="$sysconf" UNITDIR="$unitdir" BIN="$bin" >/dev/null
  grep -q '^# edited on site$' "$dest$cfg" || fail "$1: a second install replaced $cfg"
  echo "install-check: $1: $exe, $cfg, $unitdir/fibregrasp.service"
}

check default /usr/local /etc /etc/systemd/system
check moved /opt/fibregrasp /etc/opt /usr/lib/systemd/system
