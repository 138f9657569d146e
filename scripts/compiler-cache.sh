# Sourced by build.sh and sanitize.sh: compile through ccache (install-deps.sh
# installs it), so that sources compiled before, in this checkout or in another
# clone of it, are not compiled again. Paths under the checkout are hashed
# relative to it (CCACHE_BASEDIR) and the build folder's own path is left out
# of the hash (CCACHE_NOHASHDIR), so a clone elsewhere hits the same entries;
# debug info may then name the folder that compiled an object first.
# Without a writable cache folder (HOME unset, read-only), compilers run as
# they are.
launcher=()
if command -v ccache >/dev/null && cache=$(ccache -k cache_dir 2>/dev/null) && mkdir -p "$cache" 2>/dev/null &&
  [[ -w $cache ]]; then
  export CCACHE_BASEDIR=$PWD CCACHE_NOHASHDIR=true
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
