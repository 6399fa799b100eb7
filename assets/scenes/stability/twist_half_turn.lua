-- Stability case (issue 17): one edge of a 1 x 0.5 m sheet (20 x 10 cells, strain limits
-- [0.9, 1.1]) turned half a turn about the sheet's long axis in 0.1 s, the other edge held, no
-- gravity. Up to about 0.74 of the half turn the limits can hold (forced folds; step 6 needs
-- substeps); past it the two top corners are asked to be further apart than the limits allow,
-- and the run stops at step 7 with exit 1 and a message saying which pins and by how much.
local left, right = {}, {}
for j = 0, 10 do
  left[#left + 1] = j * 21
  right[#right + 1] = j * 21 + 20
end
return {
  dt = 0.01,
  steps = 10,
  gravity = {0, 0, 0},
  materials = {
    sheet = { kind = "cloth", strain_limits = {0.9, 1.1}, strain_limiting = { mode = "local" } },
  },
  meshes = { { name = "sheet", material = "sheet", grid = { size = {1, 0.5}, resolution = {20, 10} } } },
  pins = { { name = "held", mesh = "sheet", vertices = left }, { name = "turned", mesh = "sheet", vertices = right } },
  on_step = function(t, step)
    return { turned = { rotate = { axis = {1, 0, 0}, angle = math.pi * t / 0.1, center = {0.5, 0, 0} } } }
  end,
  render = { every = 1 },
}
