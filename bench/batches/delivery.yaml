batch: delivery
description: >
  bench/mission.py's delivery success rate: deliver parcel 7 from table_A to
  table_C from a random start, default sensor noise, graded by ground truth
  (the parcel on table_C's top, no contact). REPARTO_BENCH_SEEDS overrides
  the number of seeds.
mission: ../../missions/deliver_parcel.yaml
seeds: 1..20
keep_logs: none
expect:
  delivered:
    - {parcel: "${parcel}", table: "${dropoff}"}
