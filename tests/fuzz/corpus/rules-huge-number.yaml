name: e
version: "1"
stages:
  - name: s
    rules:
      - id: r
        when: length > 1e400
        then: [reject]
