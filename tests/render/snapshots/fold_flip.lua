-- Snapshot scene: half a small sheet is flipped over in a single step, so its triangles turn
-- against their start-of-step normals (the report's flipped > 0 in frame 1; drawn green).
-- 128 triangles, 8 steps, frames at steps 0, 4 and 8, 480 x 360.
return {
  name = "fold_flip",
  dt = 1 / 100,
  steps = 8,
  gravity = {0, -9.81, 0},
  materials = {
    cotton = { kind = "cloth", density = 0.1, stretch = 500, shear = 50, bend = 3e-5,
               damping = { mass = 0.05 } },
  },
  meshes = {
    { name = "sheet", material = "cotton", grid = { size = {1, 1}, resolution = {8, 8}, plane = "xz" } },
  },
  pins = {
    { name = "left", mesh = "sheet", where = function(x, y, z) return x < -0.2 end },
    { name = "right", mesh = "sheet", where = function(x, y, z) return x > 0.01 end },
  },
  -- step 3 swings the right half 144 degrees about the sheet's centre line in one step (the
  -- first frame after it is step 4); it keeps that pose afterwards
  on_step = function(t, step)
    if step == 3 then
      return { right = { rotate = { axis = {0, 0, 1}, angle = 0.8 * math.pi, center = {0, 0, 0} } } }
    end
  end,
  render = {
    every = 4,
    width = 480, height = 360,
    camera = { target = {-0.4, 0.1, 0} },   -- the sheet to the right of the overlay
    strain_range = {0.9, 1.1},
  },
}
