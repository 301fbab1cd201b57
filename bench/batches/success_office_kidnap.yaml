batch: success_office_kidnap
description: >
  Delivery success in the kidnap office (the robot is carried to the
  corridor's east end at t = 20 s without being told): deliver_kidnapped,
  the mission written for this scene (known start at home, parcel 12 from
  table_B to table_D; the estimator reports itself lost and the go_to
  retry localizes globally again). The start is fixed, so the 50 seeds vary
  the sensor and odometry noise and the filter's draws; graded by ground
  truth as success_office.
mission: ../../missions/deliver_kidnapped.yaml
scenes: [office_kidnap]
seeds: 0..49
keep_logs: failures
expect:
  delivered:
    - {parcel: "${parcel}", table: "${dropoff}"}
