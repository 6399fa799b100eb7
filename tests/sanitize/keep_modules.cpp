// Linked into every executable of a sanitizer build (TAUT_SANITIZE) only. Mesa unloads its GL
// driver (llvmpipe) when the EGL display goes, before LeakSanitizer looks at the heap at exit; the
// driver's leaks then show as "<unknown module>" and no suppression can tell them from ours. With
// dlclose a no-op the driver stays mapped, its frames keep their module names, and
// scripts/sanitize.supp suppresses them by name. An executable's definition takes precedence over
// libc's for every library in the process.
extern "C" int dlclose(void*) { return 0; }
