-- Snapshot scene: a soft sheet hangs from two corners that close in with strain limits measured but not
-- enforced (strain_limiting = false), far beyond its narrow limits: the heatmap saturates red
-- where gravity stretches it and blue along the squeezed top edge.
-- 200 triangles, 12 steps, frames at steps 0, 6 and 12, 480 x 360.
return {
  name = "overstrain",
  dt = 1 / 100,
  steps = 12,
  gravity = {0, -9.81, 0},
  materials = {
    rubber = { kind = "cloth", density = 0.2, stretch = 20, shear = 5, bend = 3e-5,
               damping = { mass = 0.05 },
               strain_limits = {0.98, 1.02}, strain_limiting = false },
  },
  meshes = {
    { name = "sheet", material = "rubber",
      grid = { size = {1, 1}, resolution = {10, 10}, center = {0, 1, 0}, plane = "xz" } },
  },
  pins = {
    { name = "left", mesh = "sheet", where = function(x, y, z) return z > 0.49 and x < -0.49 end },
    { name = "right", mesh = "sheet", where = function(x, y, z) return z > 0.49 and x > 0.49 end },
  },
  -- the corners close in by 0.3 m in the first steps: the top edge is squeezed (blue) while
  -- gravity stretches the rest (red)
  on_step = function(t, step)
    local d = 0.15 * math.min(1, (step + 1) / 4)
    return { left = { translate = {d, 0, 0} }, right = { translate = {-d, 0, 0} } }
  end,
  render = {
    every = 6,
    width = 480, height = 360,
    camera = { target = {-0.3, 0.75, 0} },
  },
}
