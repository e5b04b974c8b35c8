note: Explicit YAML tags (!!int, !!set, !custom) are refused; a rule base holds plain values, and quoted text.
rules: |
  name: tagged
  version: !!str 1
  stages: []
want_error:
  - "rules.yaml:2:10: E106 explicit tags (!!str) are not allowed: write a plain value (quote text)"
