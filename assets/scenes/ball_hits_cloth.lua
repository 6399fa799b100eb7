-- After the paper's Fig. 7: a ball hits a hanging cloth. 8,192 triangles held by its top corners,
-- strain limited to [0.95, 1.05]. The ball (a rigid sphere on a straight path, 1.5 m/s forward and
-- 0.8 m/s down) strikes the sheet below its middle, pushes it ahead and passes under its lower edge,
-- and the sheet swings back. 1 s of simulated time, a frame every 10 steps.
return {
  name = "ball_hits_cloth",
  dt = 1 / 100,          -- s
  steps = 100,
  gravity = {0, -9.81, 0},

  materials = {
    cotton = {
      kind = "cloth",
      density = 0.1,      -- kg/m^2
      stretch = 500,      -- N/m
      shear = 50,         -- N/m
      bend = 3e-5,        -- N m
      damping = { mass = 0.05 },     -- 1/s
      strain_limits = {0.95, 1.05},
      strain_limiting = { solver = "ipm", mode = "local" },
    },
  },

  meshes = {
    { name = "sheet", material = "cotton",
      grid = { size = {1, 1}, resolution = {64, 64}, center = {0, 1, 0}, plane = "xy" } },
  },

  pins = {
    { name = "corners", mesh = "sheet", where = function(x, y, z) return y > 1.499 and math.abs(x) > 0.499 end },
  },

  obstacles = {
    { name = "ball", sphere = { radius = 0.15 }, position = {0, 0.95, -0.4}, velocity = {0, -0.8, 1.5} },
  },

  collisions = { response = "sdp", thickness = 2e-3 },

  render = {
    every = 10,
    camera = { eye = {1.6, 1.3, -1.6}, target = {0, 0.9, 0.1}, fov = 45 },
  },
}
