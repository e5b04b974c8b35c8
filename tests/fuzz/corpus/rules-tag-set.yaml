name: t
version: "1"
parameters: !!set {a, b}
stages: []
