#!/usr/bin/env bash
# Regenerates the parameter tables of docs/algorithms.md from the registry:
#   scripts/gen-algorithm-docs.sh [path/to/penumbra]
# Replaces everything between the BEGIN/END generated markers with the output of
# `penumbra algos --markdown`. The test Docs.AlgorithmTablesMatchTheRegistry fails
# when the two differ.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${1:-$root/build/app/penumbra}
doc=$root/docs/algorithms.md
tables=$(mktemp)
"$bin" algos --markdown >"$tables"
/usr/bin/python3 - "$doc" "$tables" <<'PY'
import sys
doc, tables = sys.argv[1], sys.argv[2]
text = open(doc).read()
begin = text.index('<!-- BEGIN generated')
begin = text.index('\n', begin) + 1
end = text.index('<!-- END generated -->')
open(doc, 'w').write(text[:begin] + open(tables).read() + text[end:])
PY
rm -f "$tables"
echo "updated $doc"
