#!/usr/bin/env bash
# The downstream stage of the test suite: each library crate stands alone, as a dependency of a
# crate outside this workspace, against the published versions of its dependencies, and is
# ready to publish.
#
# 1. Builds downstream/, a workspace of its own with five small programs, each depending on one
#    of our crates by path and on no other crate of ours. It has no [patch] section, so rapier2d
#    and every other dependency are the published versions (pinned by downstream/Cargo.lock),
#    and cpg-snake builds without its patched-rapier feature. Then runs the five programs; each
#    checks its own result (cpg-snake's run must reproduce the simulator's regression pin, which
#    the workspace records with the patched rapier2d). Its own target folder,
#    target/downstream, so the workspace's builds are left alone.
# 2. Packages the five library crates (cargo package, into target/downstream/package), without
#    the verify build (--no-verify): that build would compile each packaged crate against its
#    published dependencies, which step 1 has just done, and would double the stage's time.
#    What remains checks the manifests (cargo refuses a dependency of ours without a version,
#    and drops the test-only ones, which have none) and, below, that every package carries both
#    licence texts and its README. (A dependency that turned cpg-snake's patched-rapier on would
#    already have failed step 1, against the published rapier2d.)
#
# Exits non-zero on any failure. When the build had to update downstream/Cargo.lock (a crate of
# ours gained a dependency), it says so: commit the updated file.
set -euo pipefail
cd "$(dirname "$0")/.."

CARGO="${CARGO:-cargo}"
CRATES=(lstdq nac hier-policy cpg-snake bench-tasks)
export CARGO_TARGET_DIR="$PWD/target/downstream"
LOCK=downstream/Cargo.lock

lock_before="$(sha256sum "$LOCK" 2>/dev/null || true)"
clock=$SECONDS
"$CARGO" build --manifest-path downstream/Cargo.toml --workspace
for crate in "${CRATES[@]}"; do
    "$CARGO_TARGET_DIR/debug/$crate-alone"
done
echo "test-downstream: five programs built against published dependencies and run ($((SECONDS - clock)) s)"
if [ "$(sha256sum "$LOCK" 2>/dev/null || true)" != "$lock_before" ]; then
    echo "test-downstream: the build updated $LOCK; commit it so that the next run resolves the same versions"
fi

clock=$SECONDS
packages=()
for crate in "${CRATES[@]}"; do
    packages+=(--package "$crate")
done
# --allow-dirty: this checks that the crates package, not that the tree is committed.
"$CARGO" package "${packages[@]}" --no-verify --allow-dirty --quiet
for crate in "${CRATES[@]}"; do
    id="$("$CARGO" pkgid --package "$crate")"
    version="${id##*[#@]}"
    archive="$CARGO_TARGET_DIR/package/$crate-$version.crate"
    files="$(tar -tzf "$archive")"
    for want in LICENSE-MIT LICENSE-APACHE README.md Cargo.toml src/lib.rs; do
        if ! grep -qx "$crate-$version/$want" <<<"$files"; then
            echo "test-downstream: $archive lacks $want" >&2
            exit 1
        fi
    done
done
echo "test-downstream: ${CRATES[*]} packaged with licences and READMEs ($((SECONDS - clock)) s)"
