#!/bin/sh
# The layering check, between folders and inside them.
#
# Between folders: every #include "..." in src/ must point along an edge
# that doc/hacking.md allows (its "Which folder may use which" block:
# lines "FROM -> TO TO ..."). Fails, naming file, line and edge, on any
# include that goes the wrong way, and when the block is missing.
#
# Inside a folder (src/core, src/io, src/cli, src/lib, src/server, src/server/http,
# .../api, .../sched, .../store; a folder's subfolders are folders of
# their own): no cycle. The graph's nodes are the folder's .c and .h
# files; its edges, A -> B:
#   - A includes B: an #include "B" (or "FOLDER/B") in A, B a header of
#     the folder;
#   - A and B are .c files and A uses what B defines: A names (outside
#     comments and strings) a function or variable that B defines with
#     external linkage (a definition at the top level not marked static)
#     and A does not define itself. This is the edge a .c -> .h include
#     stands for when the header's functions live in B, whatever header
#     declares them (one header for several files, a header named after
#     none of them).
# A cycle is a closed path of such edges: headers that include each
# other, or .c files that call each other (directly or around a loop).
# Each is printed as one path and every edge of the files it joins (the
# strongly connected component), with the names that make each .c edge.
#
# Before the tree, the check runs itself on a scratch tree that holds an
# upward include, a header cycle and a call cycle, and fails unless it
# finds all three (so it cannot pass by finding nothing).
# usage: check_layers.sh [TOP_SRCDIR]
top=${1:-${top_srcdir:-.}}

# the self-test: a scratch tree with one of each fault
if [ -z "$LB_LAYERS_INNER" ]; then
	scratch=$(mktemp -d) || exit 1
	mkdir -p "$scratch/doc" "$scratch/src/core" "$scratch/src/io" \
		"$scratch/src/cli" "$scratch/src/server"
	printf '## Which folder may use which\n\n    core   ->\n    io     -> core\n\n## End\n' \
		> "$scratch/doc/hacking.md"
	printf '#include "b.h"\n' > "$scratch/src/core/a.h"
	printf '#include "core/a.h"\n' > "$scratch/src/core/b.h"
	printf '#include "io/x.h"\nint\nlb_up(void)\n{\n\treturn 0;\n}\n' \
		> "$scratch/src/core/up.c"
	printf 'int lb_x(void);\nint lb_y(void);\n' > "$scratch/src/io/x.h"
	printf '#include "x.h"\n/* lb_y */\nstatic int\nhelper(void)\n{\n\treturn lb_y();\n}\nint\nlb_x(void)\n{\n\treturn helper();\n}\n' \
		> "$scratch/src/io/x.c"
	printf '#include "x.h"\nint\nlb_y(void)\n{\n\treturn lb_x() + 1;\n}\n' \
		> "$scratch/src/io/y.c"
	printf '#include "x.h"\nint\nlb_z(void)\n{\n\treturn lb_x();\n}\n' \
		> "$scratch/src/io/z.c"
	out=$(LB_LAYERS_INNER=1 sh "$0" "$scratch" 2>&1)
	rc=$?
	rm -rf "$scratch"
	miss=""
	[ $rc -ne 0 ] || miss="$miss; it passed"
	case $out in *"src/core/up.c:1: core may not include io/x.h"*) ;;
	*) miss="$miss; no upward include" ;; esac
	case $out in *"src/core: a cycle: a.h -> b.h -> a.h"*) ;;
	*) miss="$miss; no header cycle" ;; esac
	case $out in *"src/io: a cycle: x.c -> y.c -> x.c"*) ;;
	*) miss="$miss; no call cycle" ;; esac
	case $out in *"z.c"*) miss="$miss; z.c (no cycle) named" ;; esac
	if [ -n "$miss" ]; then
		printf '%s\n' "$out"
		echo "check_layers: the self-test's scratch tree was not judged right${miss}" >&2
		exit 1
	fi
fi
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
	lib/*) echo lib ;;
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
for f in $(find core io cli lib server -name '*.[ch]' | sort); do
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
n=$(find core io cli lib server -name '*.[ch]' | wc -l)
bad=0
if [ -s "$tmp" ]; then
	cat "$tmp"
	bad=$(wc -l < "$tmp")
	echo "check_layers: $bad include(s) against the layering in $n files"
fi

# The cycles inside each folder (the graph of the comment above).
ncyc=0
for dir in core io cli lib server server/http server/api server/sched server/store; do
	[ -d "$dir" ] || continue
	files=$(find "$dir" -maxdepth 1 -name '*.[ch]' | sort)
	[ -n "$files" ] || continue
	awk -v dir="$dir" '
	function base(p) { sub(/.*\//, "", p); return p }
	FNR == 1 {
		f = base(FILENAME); nodes[++nn] = f; idx[f] = nn
		isc[f] = f ~ /\.c$/; incom = 0; depth = 0; prev = ""
	}
	{
		line = $0
		# the include, before strings go
		if (!incom && line ~ /^[ \t]*#[ \t]*include[ \t]*"/) {
			t = line; sub(/^[^"]*"/, "", t); sub(/".*/, "", t)
			if (t ~ /\//) {
				d = t; sub(/\/[^\/]*$/, "", d)
				if (d == dir)
					incl[f, base(t)] = 1
			} else
				incl[f, t] = 1
			next
		}
		# comments (across lines), strings and characters out
		out = ""
		while (line != "") {
			if (incom) {
				p = index(line, "*/")
				if (p == 0) { line = ""; break }
				line = substr(line, p + 2); incom = 0
				out = out " "
				continue
			}
			p = index(line, "/*"); q = index(line, "//")
			if (q > 0 && (p == 0 || q < p)) { out = out substr(line, 1, q - 1); line = ""; break }
			if (p == 0) { out = out line; line = ""; break }
			out = out substr(line, 1, p - 1) " "; line = substr(line, p + 2); incom = 1
		}
		gsub(/"([^"\\]|\\.)*"/, "\"\"", out)
		gsub(/\047([^\047\\]|\\.)*\047/, "0", out)
		if (out ~ /^#/) { prev = out; next }
		# definitions with external linkage, at the top level
		if (isc[f] && depth == 0 && out ~ /^[A-Za-z_][A-Za-z0-9_]*\(/ &&
		    prev !~ /(^|[^A-Za-z0-9_])static([^A-Za-z0-9_]|$)/ && out !~ /;[ \t]*$/) {
			name = out; sub(/\(.*/, "", name)
			defs[name] = (name in defs) ? defs[name] " " f : f
			own[f, name] = 1
		} else if (isc[f] && depth == 0 && out ~ /^[A-Za-z_]/ &&
			   out !~ /^(static|typedef|extern|struct|enum|union)([^A-Za-z0-9_]|$)/ &&
			   out !~ /\(/ && out ~ /(=|;)/) {
			name = out; sub(/[ \t]*(\[[^]]*\][ \t]*)*(=|;).*/, "", name)
			sub(/.*[^A-Za-z0-9_]/, "", name)
			if (name != "") {
				defs[name] = (name in defs) ? defs[name] " " f : f
				own[f, name] = 1
			}
		}
		# uses
		if (isc[f]) {
			rest = out
			while (match(rest, /[A-Za-z_][A-Za-z0-9_]*/)) {
				uses[f, substr(rest, RSTART, RLENGTH)] = 1
				rest = substr(rest, RSTART + RLENGTH)
			}
		}
		o = out; nb = gsub(/\{/, "", o); nc = gsub(/\}/, "", o)
		depth += nb - nc
		if (out ~ /[^ \t]/) prev = out
	}
	END {
		for (k in incl) {
			split(k, ab, SUBSEP)
			if (!(ab[2] in idx)) continue	# not in this folder
			edge[ab[1], ab[2]] = 1
			why[ab[1], ab[2]] = "#include \"" ab[2] "\""
		}
		for (k in uses) {
			split(k, ab, SUBSEP)
			a = ab[1]; nm = ab[2]
			if (!(nm in defs) || ((a, nm) in own)) continue
			m = split(defs[nm], bs, " ")
			for (i = 1; i <= m; i++) {
				b = bs[i]
				if (b == a) continue
				edge[a, b] = 1
				w = why[a, b]
				why[a, b] = w == "" ? nm : w ", " nm
			}
		}
		# reachability (a folder holds a few dozen files)
		for (k in edge) reach[k] = 1
		for (m = 1; m <= nn; m++) { z = nodes[m]
			for (i = 1; i <= nn; i++) { x = nodes[i]
				if (!((x, z) in reach)) continue
				for (j = 1; j <= nn; j++) { y = nodes[j]
					if ((z, y) in reach) reach[x, y] = 1 } } }
		ncy = 0
		for (i = 1; i <= nn; i++) {
			x = nodes[i]
			if (!((x, x) in reach) || (x in done)) continue
			# its component, and one closed path through x (BFS)
			nc = 0
			for (j = 1; j <= nn; j++) { y = nodes[j]
				if (y == x || (((x, y) in reach) && ((y, x) in reach))) {
					comp[++nc] = y; done[y] = 1 } }
			split("", from); split("", seen); qh = 1; qt = 0
			for (j = 1; j <= nn; j++) { y = nodes[j]
				if ((x, y) in edge) { qu[++qt] = y; seen[y] = 1; from[y] = x } }
			while (qh <= qt && !(x in seen)) {
				y = qu[qh++]
				for (j = 1; j <= nn; j++) { z = nodes[j]
					if (((y, z) in edge) && !(z in seen)) {
						seen[z] = 1; from[z] = y; qu[++qt] = z } }
			}
			path = x; y = from[x]
			while (y != x) { path = y " -> " path; y = from[y] }
			path = x " -> " path
			printf "src/%s: a cycle: %s\n", dir, path
			if (nc > 2 || path !~ /^[^ ]+ -> [^ ]+ -> [^ ]+$/)
				printf "    (its %d files: every edge between them)\n", nc
			for (j = 1; j <= nc; j++) for (l = 1; l <= nc; l++) {
				a = comp[j]; b = comp[l]
				if ((a, b) in edge) {
					w = why[a, b]
					if (length(w) > 200) {
						w = substr(w, 1, 200)
						sub(/,[^,]*$/, ", ...", w)
					}
					printf "    %s -> %s: %s\n", a, b, w
				}
			}
			ncy++
		}
		exit ncy > 0 ? 1 : 0
	}' $files || ncyc=$((ncyc + 1))
done

rm -f "$tmp"
if [ "$bad" -gt 0 ] || [ "$ncyc" -gt 0 ]; then
	[ "$ncyc" -eq 0 ] ||
		echo "check_layers: cycles inside $ncyc folder(s) (see each above; a cycle is defined at the top of tests/check_layers.sh)"
	exit 1
fi
echo "check_layers: $n files, every include along an allowed edge, no cycle inside a folder"
