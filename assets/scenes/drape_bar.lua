-- A soft rubber bar, 1 m x 0.2 m x 0.2 m, clamped at one end, sags under gravity.
-- 960 tetrahedra (20 x 4 x 2 cells); 1.5 s of simulated time.
return {
  name = "drape_bar",
  dt = 1 / 100,       -- s
  steps = 150,
  gravity = {0, -9.81, 0},

  materials = {
    rubber = {
      kind = "solid",
      density = 1000,   -- kg/m^3
      young = 2e5,      -- Pa
      poisson = 0.4,
      damping = { mass = 0.5 },  -- 1/s
    },
  },

  meshes = {
    { name = "bar", material = "rubber",
      box = { size = {1, 0.2, 0.2}, resolution = {20, 4, 4}, center = {0.5, 1, 0} } },
  },

  pins = {
    -- the face at x = 0
    { name = "clamp", mesh = "bar", where = function(x, y, z) return x < 1e-9 end },
  },

  render = {
    every = 5,
    strain_range = {0.8, 1.2},
    camera = { eye = {0.9, 1.05, 2.2}, target = {0.45, 0.75, 0}, fov = 40 },
  },
}
