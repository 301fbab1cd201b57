mission: control_only
description: only framework nodes, no skills
blackboard:
  ready: true
tree:
  sequence:
    name: root
    children:
      - check: {key: ready}
      - timeout:
          seconds: 2
          child: {wait: {seconds: 0.5}}
      - selector:
          children:
            - fail: {}
            - succeed: {name: fallback_ok}
