# Subtrees the shipped missions share: a mission says `include: [shared/navigation.yaml]`
# and calls `subtree: go_to` (docs/missions.md, "Shared subtree files").
description: >
  Navigation with recovery: go_to plans and drives, and recover is what every
  (re)plan starts with (re-localize when lost, plan, clear the recorded
  obstacles when no route exists).
subtrees:
  go_to:
    description: >
      Plan and drive. A blocked route (path_blocked), a collision or a stall
      fails follow_path and the retry recovers and replans with what the
      laser saw.
    params: [goal]
    tree:
      retry:
        name: recover_and_replan
        attempts: 4
        child:
          sequence:
            children:
              - subtree: recover
                with: {goal: "${goal}"}
              - follow_path: {}
  recover:
    description: >
      Re-localize, clear recorded obstacles, replan: when the estimator
      reports itself lost, localize globally first; then plan; when the
      planner's failure code (its failure_reason port, mapped to
      plan_failure) says no route exists or the start is blocked, forget the
      obstacles the laser reported (some may have been seen from a wrong
      pose) and fail, so that the caller's retry plans again: Nav2's "clear
      costmap" recovery, taken only when it can help (Nav2's
      WouldAPlannerRecoveryHelp).
    params: [goal]
    tree:
      sequence:
        name: relocalize_and_replan
        children:
          - selector:
              name: relocalize_if_lost
              children:
                - check: {key: localized, value: true}
                - localize_global: {mode: global, timeout_s: 60}
          - selector:
              name: plan_or_clear_obstacles
              children:
                - plan_route: {goal: "${goal}", ports: {failure_reason: plan_failure}}
                - sequence:
                    name: clear_obstacles
                    children:
                      - check: {name: clearing_helps, key: plan_failure, op: in, value: [no_path, start_in_obstacle]}
                      - set: {key: map_obstacles, value: []}
                      - fail: {name: replan_after_clearing}
