# yaml-language-server: $schema=../docs/scene.schema.json
# The office with a crate in the corridor that the map does not know.
scene: office_blocked
description: A 0.4 m crate stands in the corridor between room A's and room D's doors; the map does not know it.
extends: office
obstacles:
  - {name: crate, center: [5.0, 3.75], size: [0.4, 0.4, 0.5], color: [0.3, 0.6, 0.3]}
