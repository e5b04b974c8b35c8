note: >-
  YAML anchors and aliases are refused before anything is built: a few hundred bytes of nested
  aliases (a "billion laughs") would expand to gigabytes. Write the value out instead.
rules: |
  name: aliases
  version: "1"
  parameters:
    MAXLINELENGTH: &long {default: 50, unit: px, doc: Long lines.}
    LIMIT: *long
  stages: []
want_error:
  - "rules.yaml:4:18: E104 anchors and aliases (&long, *long) are not allowed: write the value out"
