note: >
  Named conditions that cannot stand: two that use each other, one named like a line attribute or a
  parameter (the name keeps its own meaning), one no rule uses, and one over a relation name used
  outside a quantifier (the error points at the condition's text and names the rule).
rules: |
  name: condition-errors
  version: "1"
  parameters:
    STRONG: {default: 0.9, doc: Probability of a certainly real line.}
  conditions:
    near: {when: "distance < 5 and far", doc: Close by.}
    far: {when: "near or distance > 50", doc: Far away.}
    length: {when: "true", doc: Named like a line attribute.}
    STRONG: {when: "true", doc: Named like a parameter.}
    spare: {when: "contrast > 3", doc: Used by no rule.}
    in_line: {when: "angle < 5", doc: Another line in line with this one.}
  relations:
    radius: 20
  stages:
    - name: s
      rules:
        - id: a
          when: any(near) and length > 5
          then: [{add_evidence: 1}]
        - id: b
          when: in_line
          then: [reject]
want_error:
  - "rules.yaml:6:3: E504 condition cycle: near -> far -> near [rule a]"
  - "rules.yaml:8:3: E505 condition name 'length' is taken by a built-in name: choose another"
  - "rules.yaml:9:3: E505 condition name 'STRONG' is taken by a parameter: choose another"
  - "rules.yaml:10:3: E506 condition 'spare' is used by no rule: use it or remove it"
  - "rules.yaml:11:20: E310 relation field 'angle' is only visible inside any(...), none(...) or count(...) in a line rule, or in a pair rule [rule b]"
