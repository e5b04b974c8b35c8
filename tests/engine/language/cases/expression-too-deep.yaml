note: >-
  An expression nested too deep (more than 32 parentheses, calls, not or unary minus inside one
  another, or more than 64 levels of operators, as in a long sum), or a number too large for a
  float, is refused with E201; the checker, the evaluator and the compiler walk the tree recursively.
rules: |
  name: deep
  version: "1"
  parameters:
    HUGE: {default: 1e999, doc: Too large.}
  stages:
    - name: s
      rules:
        - id: parentheses
          when: ((((((((((((((((((((((((((((((((((length > 1))))))))))))))))))))))))))))))))))
          then: [reject]
        - id: sum
          when: length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length + length > 1
          then: [reject]
        - id: literal
          when: length > 1e400
          then: [reject]
want_error:
  - "rules.yaml:4:19: E201 1e999 is not a finite number (at most about 1.8e308)"
  - "rules.yaml:9:47: E201 expression nested too deep: more than 32 parentheses, calls, 'not' or '-' inside one another [rule parentheses]"
  - "rules.yaml:12:33: E201 expression nested too deep: more than 64 levels of operators (a chain of +, * or 'and' counts one level per operator); split it with parameters [rule sum]"
  - "rules.yaml:15:24: E201 number 1e400 is too large (at most about 1.8e308) [rule literal]"
