-- Snapshot scene: a sheet hangs from its two top corners behind a sphere, a turned box and a
-- lying capsule, all static and clear of the sheet over the run (no contact), drawn shaded in the
-- obstacle colour with the box's edges sharp. The overlay is off: once the collision stage runs, its contact counts would
-- change this frame while the picture does not.
-- 128 triangles, 8 steps, frames at steps 0, 4 and 8, 480 x 360.
return {
  name = "obstacles",
  dt = 1 / 100,
  steps = 8,
  gravity = {0, -9.81, 0},
  materials = {
    cotton = { kind = "cloth", density = 0.1, stretch = 500, shear = 50, bend = 3e-5,
               damping = { mass = 0.05 } },
  },
  meshes = {
    { name = "sheet", material = "cotton",
      grid = { size = {1, 1}, resolution = {8, 8}, center = {0, 0.9, -0.35}, plane = "xy" } },
  },
  pins = {
    { name = "top", mesh = "sheet", where = function(x, y, z) return y > 1.39 and math.abs(x) > 0.49 end },
  },
  obstacles = {
    { name = "ball", sphere = { radius = 0.25 }, position = {-0.3, 0.45, 0.1} },
    { name = "crate", box = { size = {0.3, 0.3, 0.3} }, position = {0.35, 0.4, 0.05},
      rotation = { axis = {0, 1, 0}, angle = math.pi / 5 } },
    { name = "rod", capsule = { radius = 0.06, length = 0.7 }, position = {0, 0.2, 0.4},
      rotation = { axis = {0, 0, 1}, angle = math.pi / 2 } },
  },
  render = {
    every = 4,
    width = 480, height = 360,
    overlay = false,
  },
}
