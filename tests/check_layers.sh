#!/bin/sh
# The layering check: every #include "..." in src/ must point along an
# edge that doc/hacking.md allows (its "Which folder may use which" block:
# lines "FROM -> TO TO ..."). Fails, naming file, line and edge, on any
# include that goes the wrong way, and when the block is missing.
# usage: check_layers.sh [TOP_SRCDIR]
top=${1:-${top_srcdir:-.}}
doc="$top/doc/hacking.md"
[ -r "$doc" ] || { echo "check_layers: $doc: cannot read" >&2; exit 1; }
# the allowed edges: the indented lines of the block after the heading
edges=$(awk '/^## Which folder may use which/ { on = 1; next }
	     on && /^## / { exit }
	     on && /^    [a-z]+ +->/ { sub(/^ +/, ""); print }' "$doc")
[ -n "$edges" ] || { echo "check_layers: no layer edges in $doc" >&2; exit 1; }

# the module of a path under src/ (a file or an included header)
module() {
	case $1 in
	core/*) echo core ;;
	io/*) echo io ;;
	cli/*) echo cli ;;
	server/http/*) echo http ;;
	server/api/*) echo api ;;
	server/sched/*) echo sched ;;
	server/store/*) echo store ;;
	server/conf.* | server/log.*) echo base ;;
	server/*) echo daemon ;;
	*) echo "?" ;;
	esac
}

allowed() {	# allowed FROM TO
	[ "$1" = "$2" ] && return 0
	echo "$edges" | awk -v f="$1" -v t="$2" '
		$1 == f { for (i = 3; i <= NF; i++) if ($i == t) ok = 1 }
		END { exit ok ? 0 : 1 }'
}

bad=0 n=0
tmp=$(mktemp) || exit 1
cd "$top/src" || exit 1
for f in $(find core io cli server -name '*.[ch]' | sort); do
	from=$(module "$f")
	# quoted includes only: <...> are the system's and the libraries'
	grep -n '^[[:space:]]*#[[:space:]]*include[[:space:]]*"' "$f" |
	while IFS= read -r line; do
		ln=${line%%:*}
		inc=$(printf '%s\n' "$line" | sed 's/^[^"]*"\([^"]*\)".*/\1/')
		# config.h (autoconf's), and a bare name: the file's own folder
		case $inc in */*) ;; *) continue ;; esac
		to=$(module "$inc")
		if [ "$to" = "?" ] || ! allowed "$from" "$to"; then
			echo "src/$f:$ln: $from may not include $inc ($to); see doc/hacking.md"
		fi
	done
done > "$tmp"
n=$(find core io cli server -name '*.[ch]' | wc -l)
if [ -s "$tmp" ]; then
	cat "$tmp"
	bad=$(wc -l < "$tmp")
	rm -f "$tmp"
	echo "check_layers: $bad include(s) against the layering in $n files"
	exit 1
fi
rm -f "$tmp"
echo "check_layers: $n files, every include along an allowed edge"
