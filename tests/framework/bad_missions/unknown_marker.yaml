# expect: 4:27 skill 'fetch' parameter 'marker_id': scene 'office' has no marker 33
mission: m
scene: office
tree: {fetch: {marker_id: 33}}
