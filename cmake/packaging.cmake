# Debian package of everything `cmake --install` installs (the prodeb tool, the shipped models,
# the headers, the CMake package and the pkg-config file): `cpack -G DEB` in the build directory.
# The tool is compiled for PRODEB_MARCH (default: native, this machine's instruction set); a package
# meant for other machines should be built with -DPRODEB_MARCH=x86-64-v2 (or x86-64, or v3).
set(CPACK_PACKAGE_NAME prodeb)
set(CPACK_PACKAGE_VENDOR "prodeb")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_RESOURCE_FILE_LICENSE ${PROJECT_SOURCE_DIR}/LICENSE)
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "projector deblurring: compensation images for blurring surfaces (ProDebNet and classical methods)")
set(CPACK_PACKAGE_CONTACT "prodeb developers <prodeb@example.invalid>")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_GENERATOR DEB)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)       # Depends: from the tool's shared libraries (dpkg-shlibdeps)
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "libxsimd-dev")  # the headers need it; the tool does not
if(PRODEB_MARCH)
  string(APPEND CPACK_DEBIAN_PACKAGE_DESCRIPTION "${CPACK_PACKAGE_DESCRIPTION_SUMMARY}\n The prodeb tool in this package was compiled with -march=${PRODEB_MARCH}.")
endif()
include(CPack)
