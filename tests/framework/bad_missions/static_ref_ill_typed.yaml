# expect: 5:22 skill 'fetch' parameter 'marker_id': expected integer, got string 'seven' (from ${parcel})
mission: m
blackboard: {parcel: seven}
tree:
  fetch: {marker_id: "${parcel}"}
