-- Snapshot scene: the render.scalar choices. A soft sheet hanging from two corners, drawn by its
-- speed (white at rest to red at the frame's fastest face, the legend titled "speed, m/s", no
-- "< lo" swatch), with the compact overlay of a small frame.
-- 200 triangles, 12 steps, frames at steps 0, 6 and 12, 480 x 360.
return {
  name = "scalars",
  dt = 1 / 100,
  steps = 12,
  materials = {
    rubber = { kind = "cloth", density = 0.2, stretch = 20, shear = 5, bend = 3e-5,
               damping = { mass = 0.05 },
               strain_limits = {0.9, 1.1}, strain_limiting = false },
  },
  meshes = {
    { name = "sheet", material = "rubber",
      grid = { size = {1, 1}, resolution = {10, 10}, center = {0, 1, 0}, plane = "xz" } },
  },
  pins = {
    { name = "top", mesh = "sheet", where = function(x, y, z) return z > 0.49 and math.abs(x) > 0.49 end },
  },
  render = {
    every = 6,
    width = 480, height = 360,
    scalar = "speed",
    camera = { target = {-0.2, 0.75, 0} },
  },
}
