# expect: 5:22 undefined blackboard value '${parcle}' (did you mean 'parcel'?)
mission: m
blackboard: {parcel: 7}
tree:
  fetch: {marker_id: "${parcle}"}
