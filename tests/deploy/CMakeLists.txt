# Deployment checks (issue 6): no container engine needed. deploy_test.py parses docker/Dockerfile,
# docker/compose.yml and deploy/*.yaml and checks them against each other and against
# `sigparam-server --help`; yamllint checks the YAML with the repository's .yamllint.
# python3 and yamllint come from scripts/install-deps.sh; where one is missing its test fails.
find_program(SIGPARAM_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(SIGPARAM_YAMLLINT NAMES yamllint)
add_test(NAME deploy_manifests
  COMMAND ${SIGPARAM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/deploy_test.py
          --root ${CMAKE_SOURCE_DIR}
          --server $<TARGET_FILE:sigparam-server>
          --cli $<TARGET_FILE:sigparam>)
add_test(NAME deploy_yamllint
  COMMAND ${SIGPARAM_YAMLLINT} --strict -c ${CMAKE_SOURCE_DIR}/.yamllint
          ${CMAKE_SOURCE_DIR}/deploy ${CMAKE_SOURCE_DIR}/docker/compose.yml)
set_tests_properties(deploy_manifests deploy_yamllint PROPERTIES LABELS deploy TIMEOUT 60)
