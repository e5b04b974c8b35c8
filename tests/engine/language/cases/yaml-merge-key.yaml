note: Merge keys (<<) are refused; write the keys out.
rules: |
  name: merged
  version: "1"
  parameters:
    MAXLINELENGTH:
      <<: {unit: px, doc: Long lines.}
      default: 50
  stages: []
want_error:
  - "rules.yaml:5:5: E108 merge keys (<<) are not allowed: write the keys out"
