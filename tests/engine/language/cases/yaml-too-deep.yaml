note: Lists and mappings nested more than 64 deep are refused (reading them would exhaust Python's stack).
rules: |
  name: deep
  version: "1"
  description: [[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]
  stages: []
want_error:
  - "rules.yaml:3:78: E105 lists and mappings nested more than 64 deep"
