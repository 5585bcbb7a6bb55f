# The page of `stylecast view` (http://HOST:8765/): web/index.html and view.js, with three.js
# from npm (web/node_modules, installed by scripts/setup) vendored beside them, so the page works
# offline and the build carries everything it loads. `stylecast view` serves
# <bin>/../share/stylecast/web: build/share/stylecast/web here, PREFIX/share/stylecast/web installed.
set(web_dir ${CMAKE_BINARY_DIR}/share/stylecast/web)
set(three_dir ${CMAKE_CURRENT_SOURCE_DIR}/node_modules/three)
# source|name in web_dir
set(page_files ${CMAKE_CURRENT_SOURCE_DIR}/index.html|index.html ${CMAKE_CURRENT_SOURCE_DIR}/view.js|view.js)
if(EXISTS ${three_dir}/build/three.module.js)
  # three.module.js imports ./three.core.js.
  list(APPEND page_files ${three_dir}/build/three.module.js|three.module.js ${three_dir}/build/three.core.js|three.core.js
       ${three_dir}/LICENSE|three.LICENSE)
else()
  message(WARNING "web/node_modules/three is not installed (scripts/setup runs npm ci --prefix web): "
                  "the page of stylecast view cannot draw; Foxglove still can")
endif()
set(page_outputs)
foreach(pair ${page_files})
  string(REPLACE "|" ";" pair "${pair}")
  list(GET pair 0 source)
  list(GET pair 1 name)
  add_custom_command(OUTPUT ${web_dir}/${name} COMMAND ${CMAKE_COMMAND} -E copy ${source} ${web_dir}/${name}
                     DEPENDS ${source} VERBATIM)
  list(APPEND page_outputs ${web_dir}/${name})
endforeach()
add_custom_target(stylecast_web_page ALL DEPENDS ${page_outputs})
install(FILES ${page_outputs} DESTINATION ${CMAKE_INSTALL_DATADIR}/stylecast/web COMPONENT runtime)
