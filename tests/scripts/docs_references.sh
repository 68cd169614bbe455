#!/usr/bin/env bash
# Every document a comment cites is in the repository: each "docs/<name>.md §N" in the source tree
# names a numbered heading ("## N. ...") of that file, and no comment cites a file outside the
# repository (the specification, notes or style guide it was written from) or an issue number.
#   bash tests/scripts/docs_references.sh <gaitsynth-binary> <source-dir>
set -uo pipefail
src="${2:?usage: docs_references.sh <binary> <source-dir>}"
cd "$src" || exit 1
failures=0
fail() { printf 'FAIL  %s\n' "$*"; failures=$((failures + 1)); }

mapfile -t files < <(git ls-files 2>/dev/null || find . -type f -not -path './build*' -not -path './.git/*')
sources=()
for f in "${files[@]}"; do
  case "$f" in
    build/*|*/node_modules/*|*package-lock.json|docs/*) continue ;;
    *.cpp|*.hpp|*.h|*.js|*.mjs|*.sh|*.html|*.css|*.txt|*.yaml|*.yml|*.md|*Dockerfile|CMakeLists.txt) sources+=("$f") ;;
  esac
done
((${#sources[@]} > 0)) || { echo "FAIL  no source files found under $src"; exit 1; }

checked=0
while IFS= read -r hit; do
  file="${hit%%:*}"; rest="${hit#*:}"; line="${rest%%:*}"; ref="${rest#*:}"
  doc="${ref%% §*}"; section="${ref##*§}"
  if [[ ! -f $doc ]]; then
    fail "$file:$line cites $doc, which does not exist"
  elif ! grep -Eq "^#{2,4} ${section//./\\.}\. " "$doc"; then
    fail "$file:$line cites $doc §$section: no heading '## $section. ...' there"
  fi
  checked=$((checked + 1))
done < <(grep -HnoE 'docs/[a-z-]+\.md §[0-9]+(\.[0-9]+)*' "${sources[@]}")

# citations of what a clone does not have
while IFS= read -r hit; do
  fail "$hit: cites a document outside the repository or an issue"
done < <(grep -HnE '(SPEC( §|\.md|'"'"'s|\b)|NOTES-[a-z]|STYLE §|\bissue [0-9]+|\(issue [0-9])' "${sources[@]}" |
         grep -v '^tests/scripts/docs_references\.sh:' |
         grep -v "'SPEC'")  # a test that the page shows no such jargon quotes it

echo "docs references: $checked citations of docs/ checked, $failures problems"
((failures == 0))
