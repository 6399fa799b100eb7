-- Snapshot scene: a sheet falls onto a ramp (a half-space plane tilted to tan = 0.5) with friction
-- 0.8, lands and stays where it landed; a solid floor (the `ground` key) lies below, drawn as the
-- ground at its height. The overlay is off (its contact counts change while the picture does not).
-- 128 triangles, 30 steps, frames at steps 0, 15 and 30, 480 x 360.
return {
  name = "floor_friction",
  dt = 1 / 100,
  steps = 30,
  materials = {
    cotton = { kind = "cloth", density = 0.1, stretch = 500, shear = 50, bend = 3e-5,
               damping = { mass = 0.05 }, strain_limits = {0.95, 1.05},
               strain_limiting = { mode = "local" } },
  },
  meshes = {
    { name = "sheet", material = "cotton",
      grid = { size = {0.4, 0.4}, resolution = {8, 8}, center = {0, 0.45, 0}, plane = "xz" } },
  },
  ground = { height = 0, friction = 0.8 },
  obstacles = {
    { name = "ramp", plane = { normal = {-0.4472136, 0.8944272, 0}, offset = 0.3 }, friction = 0.8 },
  },
  collisions = { thickness = 2e-3 },
  render = {
    every = 15,
    width = 480, height = 360,
    overlay = false,
    camera = { eye = {-0.8, 1.3, 1.1}, target = {0, 0.3, 0}, fov = 45 },
  },
}
