subtrees:
  wave_at:
    params: [where]
    tree: {wav: {where: "${where}"}}
