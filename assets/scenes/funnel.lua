-- After the paper's Table 1 ("funnel"): a falling ball pushes three layers through a funnel.
-- Three sheets of 800 triangles, 1.5 cm apart, lie over the mouth of a fixed funnel (a triangle
-- mesh obstacle, assets/meshes/funnel.obj from make_surfaces.py: radius 0.55 m at the top, 0.2 m
-- at the neck); a ball of radius 0.1 m comes down at 1 m/s and drives them through the neck.
-- Strain limits [0.9, 1.1]; 0.8 s.
-- The mouth is wider than the sheets (their corners are 0.495 m from the axis), so they fall in
-- whole instead of draping over the open rim, and the neck leaves the layers 10 cm around the
-- ball to fold in. With a 0.4 m mouth and a 0.12 m neck (2 cm around the ball) the 3.5 cm
-- triangles could not fold within their limits and the full run failed at step 60; see
-- docs/collisions.md for the variants measured.
local layer = function(name, y)
  return { name = name, material = "cotton",
           grid = { size = {0.7, 0.7}, resolution = {20, 20}, center = {0, y, 0}, plane = "xz" } }
end

return {
  name = "funnel",
  dt = 1 / 100,          -- s
  steps = 80,
  gravity = {0, -9.81, 0},

  materials = {
    cotton = {
      kind = "cloth",
      density = 0.1,      -- kg/m^2
      stretch = 500,      -- N/m
      shear = 50,         -- N/m
      bend = 3e-5,        -- N m
      damping = { mass = 0.1 },      -- 1/s
      strain_limits = {0.9, 1.1},
      strain_limiting = { solver = "ipm", mode = "local" },
    },
  },

  meshes = { layer("bottom", 0.42), layer("middle", 0.435), layer("top", 0.45) },

  obstacles = {
    { name = "funnel", mesh = { file = "../meshes/funnel.obj" }, position = {0, 0, 0} },
    { name = "ball", sphere = { radius = 0.1 }, position = {0, 0.58, 0}, velocity = {0, -1.0, 0} },
  },

  collisions = { response = "sdp", thickness = 2e-3 },

  render = {
    every = 5,
    camera = { eye = {0.9, 1.1, -1.0}, target = {0, 0.25, 0}, fov = 45 },
  },
}
