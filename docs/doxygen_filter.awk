# Doxygen INPUT_FILTER for the public headers: the plain `//` comment block under `#pragma once`
# (each header's description of its model, formulas and contracts) becomes the file's
# documentation, shown verbatim (its formulas are aligned plain text). Every line keeps its number.
function flush(   i, out) {
  for (i = 1; i <= n; ++i) {
    out = block[i]
    if (i == 1) out = "/** \\verbatim" out
    if (i == n) out = out " \\endverbatim \\file */"
    print out
  }
  n = 0
}
NR == 1 { top = ($0 ~ /^#pragma once/); print; next }
top && /^\/\/([^\/]|$)/ {
  line = substr($0, 3)
  gsub(/\*\//, "* /", line)  # the block is one C comment
  block[++n] = line
  next
}
top { flush(); top = 0 }
{ print }
END { flush() }
