note: >
  A part of a condition written once under conditions: and used by its name, in a quantifier of a
  line rule and in a pair rule; its names are read where it is used (angle and endpoint_distance
  are relation names there), and a condition may use another.
rules: |
  name: named-conditions
  version: "1"
  parameters:
    COLLINEAR: {default: 5, unit: deg, doc: Largest angle between two pieces of one edge.}
    CONTINUE: {default: 10, unit: px, doc: Largest gap between two pieces of one edge.}
  conditions:
    collinear_piece:
      when: angle < COLLINEAR and endpoint_distance < CONTINUE
      doc: Another piece of this line's edge, in line with it and end to end.
    strong_piece:
      when: collinear_piece and other.probability >= 0.9
      doc: A piece of this line's edge that is certainly real.
  relations:
    radius: CONTINUE
  stages:
    - name: evidence
      rules:
        - id: continues-strong
          when: length < 20 and any(strong_piece)
          then: [{add_evidence: 2}]
    - name: joining
      rules:
        - id: join-pieces
          for: pair
          when: collinear_piece and b.probability >= 0.9
          then: [join]
want:
  parameters: {COLLINEAR: 5, CONTINUE: 10}
  rules:
    continues-strong:
      - "length: line number px"
      - "angle: relation number deg"
      - "COLLINEAR: parameter number deg"
      - "endpoint_distance: relation number px"
      - "CONTINUE: parameter number px"
      - "other.probability: other number"
    join-pieces:
      - "angle: relation number deg"
      - "COLLINEAR: parameter number deg"
      - "endpoint_distance: relation number px"
      - "CONTINUE: parameter number px"
      - "b.probability: b number"
