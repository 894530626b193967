# Passed with -DCMAKE_PROJECT_INCLUDE when building an interface package against the ROS 2
# wheels from PyPI. The wheels' exported `*__rosidl_generator_py` targets carry the include
# directories of the machine that built them (/opt/python/cp311-cp311/include/python3.11 ...),
# which CMake rejects at generate time. At the end of configure, replace every non-existent
# include directory of those targets with this interpreter's Python and numpy include dirs.
# The venv itself is left untouched.

function(_feed_fix_wheel_include_dirs)
  if(NOT Python3_EXECUTABLE)
    message(FATAL_ERROR "fix_wheel_includes.cmake: pass -DPython3_EXECUTABLE=<venv>/bin/python")
  endif()
  execute_process(
    COMMAND "${Python3_EXECUTABLE}" -c
      "import sysconfig, numpy; print(sysconfig.get_paths()['include'] + ';' + numpy.get_include(), end='')"
    OUTPUT_VARIABLE _py_includes
    RESULT_VARIABLE _rc)
  if(NOT _rc EQUAL 0)
    message(FATAL_ERROR "fix_wheel_includes.cmake: cannot ask ${Python3_EXECUTABLE} for its include dirs")
  endif()
  get_property(_targets DIRECTORY "${CMAKE_SOURCE_DIR}" PROPERTY IMPORTED_TARGETS)
  set(_fixed 0)
  foreach(_t IN LISTS _targets)
    if(NOT _t MATCHES "__rosidl_generator_py$")
      continue()
    endif()
    get_target_property(_incs ${_t} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _incs)
      continue()
    endif()
    set(_new "")
    set(_changed FALSE)
    foreach(_d IN LISTS _incs)
      if(_d MATCHES "^\\$<" OR EXISTS "${_d}")
        list(APPEND _new "${_d}")
      else()
        set(_changed TRUE)
      endif()
    endforeach()
    if(_changed)
      list(APPEND _new ${_py_includes})
      list(REMOVE_DUPLICATES _new)
      set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_new}")
      math(EXPR _fixed "${_fixed} + 1")
    endif()
  endforeach()
  message(STATUS "fix_wheel_includes: rewrote the include dirs of ${_fixed} wheel target(s) to ${_py_includes}")
endfunction()

cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _feed_fix_wheel_include_dirs)
