#!/usr/bin/env bash
# The storage contract suite (tests/server/test_storage_contract.cpp) against a real PostgreSQL 15
# that this script starts (tests/scripts/lib/pg_env.sh) and stops. Registered with CTest:
#   bash tests/scripts/pg_storage.sh <gaitsynth-binary> <source-dir>
set -uo pipefail
binary=$1 src=$2
tests="$(dirname "$binary")/test_server"
source "$src/tests/scripts/lib/pg_env.sh"
if ! pg_available; then echo "SKIPPED: PostgreSQL 15 is not installed (scripts/install-deps.sh installs postgresql-15)"; exit 0; fi
pg_start || { echo "FAIL: could not start PostgreSQL"; exit 1; }
echo "PostgreSQL 15 on port $PG_PORT"
GAITSYNTH_TEST_PG_URL=$PG_URL "$tests" --gtest_filter='Stores/*/postgresql' --gtest_brief=0 2>&1 | tail -40
rc=${PIPESTATUS[0]}
exit "$rc"
