-- a scene with a syntax error: the comma after line 4 is missing, so Lua stops at line 5
return {
  dt = 0.01,
  steps = 10
  materials = {},
}
