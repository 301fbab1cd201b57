# yaml-language-server: $schema=../docs/scene.schema.json
# The office where the robot is carried away (without being told) 20 s in,
# and a crate appears in the corridor at 30 s and goes away at 90 s.
scene: office_kidnap
description: Kidnap at t = 20 s to the corridor's east end; a crate appears at 30 s and is removed at 90 s.
extends: office
events:
  - {at_s: 20.0, kidnap: [8.5, 4.0, 180]}
  - {at_s: 30.0, add_obstacle: {name: crate, center: [6.0, 3.75], size: [0.4, 0.4, 0.5]}}
  - {at_s: 90.0, remove_obstacle: crate}
