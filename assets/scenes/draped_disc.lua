-- A round cloth read from a mesh file (assets/meshes/disc.obj, written by make_disc.py), held at
-- its centre, drapes under gravity like a tablecloth over a pole. 384 triangles, 1.5 s.
return {
  name = "draped_disc",
  dt = 1 / 100,          -- s
  steps = 150,

  materials = {
    cotton = {
      kind = "cloth",
      density = 0.1,      -- kg/m^2
      stretch = 500,      -- N/m
      shear = 50,         -- N/m
      bend = 3e-5,        -- N m
      damping = { mass = 0.1 },      -- 1/s
      strain_limits = {0.95, 1.05},
      strain_limiting = { solver = "ipm", mode = "local" },
    },
  },

  meshes = {
    -- the path is relative to this scene file; the disc is stored flat at y = 0 with radius 0.5 m
    { name = "disc", material = "cotton", file = "../meshes/disc.obj", scale = 1.0, translate = {0, 1, 0} },
  },

  pins = {
    -- the centre vertex and its first ring (radius 0.0625 m)
    { name = "centre", mesh = "disc", where = function(x, y, z) return x * x + z * z < 0.07 ^ 2 end },
  },

  render = {
    every = 5,
    camera = { eye = {0.9, 1.1, -1.0}, target = {0, 0.65, 0}, fov = 45 },
  },
}
