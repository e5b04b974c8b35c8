version: 1
lighting:
  - {name: 2001-13-45, kind: diffuse}
