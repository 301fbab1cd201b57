batch: success_office
description: >
  Delivery success in the office: deliver_parcel (parcel 7 from table_A to
  table_C) from a seeded random start with the default sensor noise, 200
  seeds. A run counts when the tree succeeds, parcel 7 ends resting on
  table_C's top and the base never touched the scene (ground truth, in the
  worker). bench/success.py runs it and keeps the summary.
mission: ../../missions/deliver_parcel.yaml
seeds: 0..199
keep_logs: failures
expect:
  delivered:
    - {parcel: "${parcel}", table: "${dropoff}"}
