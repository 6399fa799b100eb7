-- A woven square, its threads at 45 degrees to its edges, falls onto a ball. The threads barely
-- stretch (1%), but the weave shears freely, so the cloth wraps the ball in folds that isotropic
-- limits of 1% would not allow. The heatmap shows the shear between the threads. 512 triangles,
-- 0.8 s of simulated time.
return {
  name = "woven_drape",
  dt = 1 / 100,          -- s
  steps = 80,

  materials = {
    twill = {
      kind = "cloth",
      density = 0.15,     -- kg/m^2
      stretch = 500,      -- N/m
      shear = 5,          -- N/m: a loose weave
      bend = 3e-5,        -- N m
      damping = { mass = 0.1 },   -- 1/s
      -- warp and weft within 1%; their shear |a^T S b| up to 0.3 (about 35 degrees between threads)
      strain_limits = { warp = {0.99, 1.01}, weft = {0.99, 1.01}, shear = 0.3, warp_direction = {1, 0, 1} },
    },
  },

  meshes = {
    { name = "square", material = "twill", grid = { size = {1, 1}, resolution = {16, 16}, center = {0, 0.55, 0}, plane = "xz" } },
  },

  obstacles = {
    { name = "ball", sphere = { radius = 0.25 }, position = {0, 0.25, 0} },
  },

  collisions = { thickness = 2e-3 },

  render = {
    every = 4,
    scalar = "shear",
    camera = { eye = {1.2, 1.1, -1.3}, target = {0, 0.25, 0}, fov = 45 },
  },
}
