batch: office_robustness
description: >
  Deliveries from a random start in the office and in the blocked office,
  to two tables, with two laser noise levels.
mission: ../../missions/deliver_parcel.yaml
scenes: [office, office_blocked]
seeds: 0..9
set:
  dropoff: [table_C, table_D]
world:
  start: [random]
  laser_noise_std_m: [0.01, 0.03]
time_limit_s: 600
keep_logs: failures
expect:
  delivered:
    - {parcel: "${parcel}", table: "${dropoff}"}
