# The client SDK and remote CLI commands are added in the next commit.
if(SIGPARAM_BUILD_TESTS)
endif()
