#!/usr/bin/env bash
# Fills fuzz/corpus/<target>/ with seeds from the shipped files (run from the repository root
# or from fuzz/). The corpora themselves are not committed; fuzz/seeds/ holds the few seeds that
# are not shipped files. A plan from `workcell plan --out` is added when PLAN is given:
#   PLAN=/tmp/p.json fuzz/seed.sh
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
corpus="$root/fuzz/corpus"
mkdir -p "$corpus"/{scene_toml,dh_toml,urdf,plan_json}
cp "$root"/scenes/*.toml "$root"/fuzz/seeds/scene_toml/*.toml "$corpus/scene_toml/"
cp "$root"/robots/*.dh.toml "$corpus/dh_toml/"
cp "$root"/robots/*.urdf "$corpus/urdf/"
cp "$root"/fuzz/seeds/plan_json/*.json "$corpus/plan_json/"
if [[ -n "${PLAN:-}" ]]; then
    cp "$PLAN" "$corpus/plan_json/full_plan.json"
fi
ls "$corpus"/* | head -n 40
