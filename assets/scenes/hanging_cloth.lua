-- A square sheet of cotton, held horizontally by two corners, falls and swings under gravity.
-- The default scene: 2,048 triangles, 2 s of simulated time, a frame every 4 steps.
return {
  name = "hanging_cloth",
  dt = 1 / 100,          -- s
  steps = 200,
  gravity = {0, -9.81, 0},

  materials = {
    cotton = {
      kind = "cloth",
      density = 0.1,      -- kg/m^2
      stretch = 500,      -- N/m
      shear = 50,         -- N/m
      bend = 3e-5,        -- N m
      damping = { mass = 0.05 },     -- 1/s
      strain_limits = {0.95, 1.05},  -- enforced every step (and the heatmap's range)
      -- local SL zones (the paper's 5.1, for small steps): only the stretched region near the pins
      -- is projected; "global" gives the same limits at about 15x the cost here
      strain_limiting = { solver = "ipm", mode = "local" },
    },
  },

  meshes = {
    {
      name = "sheet",
      material = "cotton",
      grid = { size = {1, 1}, resolution = {32, 32}, center = {0, 1, 0}, plane = "xz" },
    },
  },

  pins = {
    -- the two corners on the far edge (z = +0.5)
    { name = "corners", mesh = "sheet", where = function(x, y, z) return z > 0.49 and math.abs(x) > 0.49 end },
  },

  render = {
    every = 4,
    width = 1280, height = 720,
    camera = { eye = {1.25, 1.15, -1.35}, target = {0, 0.45, 0.15}, fov = 45 },
  },
}
