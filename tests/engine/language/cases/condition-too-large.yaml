note: >
  Conditions that use one another twice each multiply: twelve levels make 4096 copies of the last,
  more than an expression may hold once its conditions are put in.
rules: |
  name: condition-too-large
  version: "1"
  conditions:
    c0: {when: "c1 or c1", doc: Twice the next.}
    c1: {when: "c2 or c2", doc: Twice the next.}
    c2: {when: "c3 or c3", doc: Twice the next.}
    c3: {when: "c4 or c4", doc: Twice the next.}
    c4: {when: "c5 or c5", doc: Twice the next.}
    c5: {when: "c6 or c6", doc: Twice the next.}
    c6: {when: "c7 or c7", doc: Twice the next.}
    c7: {when: "c8 or c8", doc: Twice the next.}
    c8: {when: "c9 or c9", doc: Twice the next.}
    c9: {when: "c10 or c10", doc: Twice the next.}
    c10: {when: "c11 or c11", doc: Twice the next.}
    c11: {when: "c12 or c12", doc: Twice the next.}
    c12: {when: "length > 1", doc: The last.}
  stages:
    - name: s
      rules:
        - id: r
          when: c0
          then: [reject]
want_error:
  - "rules.yaml:21:15: E201 expression too large once its conditions are put in: more than 64 levels of operators or 4096 parts; use fewer conditions inside one another [rule r]"
