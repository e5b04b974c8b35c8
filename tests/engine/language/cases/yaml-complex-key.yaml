note: A list or mapping as a mapping key ("? " keys) is refused; keys are names. Nested ones cost seconds each to read.
rules: |
  name: complex
  version: "1"
  parameters:
    ? [MAXLINELENGTH]
    : {default: 50, unit: px, doc: Long lines.}
  stages: []
want_error:
  - "rules.yaml:4:5: E107 a list or mapping as a mapping key is not allowed: keys are names"
