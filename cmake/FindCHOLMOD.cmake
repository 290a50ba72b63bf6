# Finds SuiteSparse CHOLMOD (Debian 12 ships SuiteSparse 5.12 without CMake config files).
# Defines CHOLMOD_FOUND, CHOLMOD_INCLUDE_DIRS, CHOLMOD_LIBRARIES.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
find_library(CHOLMOD_LIBRARY cholmod)
find_library(SUITESPARSE_CONFIG_LIBRARY suitesparseconfig)
foreach(lib amd colamd camd ccolamd)
  string(TOUPPER ${lib} LIB)
  find_library(${LIB}_LIBRARY ${lib})
endforeach()
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(CHOLMOD REQUIRED_VARS CHOLMOD_LIBRARY CHOLMOD_INCLUDE_DIR SUITESPARSE_CONFIG_LIBRARY)
if(CHOLMOD_FOUND)
  set(CHOLMOD_INCLUDE_DIRS ${CHOLMOD_INCLUDE_DIR})
  set(CHOLMOD_LIBRARIES ${CHOLMOD_LIBRARY} ${AMD_LIBRARY} ${COLAMD_LIBRARY} ${CAMD_LIBRARY}
      ${CCOLAMD_LIBRARY} ${SUITESPARSE_CONFIG_LIBRARY})
endif()
mark_as_advanced(CHOLMOD_INCLUDE_DIR CHOLMOD_LIBRARY SUITESPARSE_CONFIG_LIBRARY)
