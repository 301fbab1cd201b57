batch: success_office_blocked
description: >
  Delivery success in the blocked office (a crate the map does not know in
  the corridor): deliver_blocked_corridor, the mission written for this
  scene (parcel 7 from table_A to table_D; follow_path stops at the crate
  and the route is replanned around what the laser saw), from a seeded
  random start, 50 seeds, graded by ground truth as success_office.
mission: ../../missions/deliver_blocked_corridor.yaml
scenes: [office_blocked]
seeds: 0..49
keep_logs: failures
expect:
  delivered:
    - {parcel: "${parcel}", table: "${dropoff}"}
