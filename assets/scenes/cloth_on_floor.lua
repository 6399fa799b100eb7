-- A sheet dropped onto a ball that rests on a solid floor: it drapes over the ball and settles on
-- the floor around it. The floor is the `ground` key (a half-space obstacle, tested exactly);
-- without it the ground is only drawn and the cloth would fall through. 1,152 triangles, 1.2 s.
return {
  name = "cloth_on_floor",
  dt = 1 / 100,          -- s
  steps = 120,

  materials = {
    cotton = {
      kind = "cloth",
      density = 0.1,      -- kg/m^2
      stretch = 500,      -- N/m
      shear = 50,         -- N/m
      bend = 3e-5,        -- N m
      damping = { mass = 0.1 },      -- 1/s
      strain_limits = {0.95, 1.05},
      strain_limiting = { solver = "ipm", mode = "auto" },
    },
  },

  meshes = {
    { name = "sheet", material = "cotton",
      grid = { size = {1.2, 1.2}, resolution = {24, 24}, plane = "xz", center = {0, 0.55, 0} } },
  },

  ground = { height = 0 },
  obstacles = {
    { name = "ball", sphere = { radius = 0.25 }, position = {0, 0.25, 0} },
  },
  collisions = { response = "sdp", thickness = 2e-3 },

  render = {
    every = 10,
    camera = { eye = {0.9, 0.75, 1.05}, target = {0, 0.15, 0}, fov = 45 },
  },
}
