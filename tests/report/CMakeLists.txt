# The HTML report in a real browser (headless Chromium, Debian's chromium): a Complex trial from
# gmapp plan and a bench report, each checked from its screenshot and the page's own state
# (tests/report/check_report.py). Labelled `report`, outside the sanitizers' `cpu` runs: the
# browser, not the library, is what these test.
set(G $<TARGET_FILE:gmapp_cli>)
set(R ${CMAKE_CURRENT_BINARY_DIR})
set(CHECK ${CMAKE_CURRENT_SOURCE_DIR}/check_report.py)
add_test(NAME report.plan_complex
         COMMAND sh -c "\"$0\" plan --scene complex --trials 1 --plan-time fixed:5 --quiet --report \"$1/complex.html\" && \"$2\" \"$3\" \"$1/complex.html\" --expect plan --screenshot \"$1/complex.png\" --max-render-ms 2000"
                 ${G} ${R} ${Python3_EXECUTABLE} ${CHECK})
add_test(NAME report.bench
         COMMAND sh -c "\"$0\" bench table1 --scenes trap,opening --devices cpu,cuda --steps 20,50 --trials 1 --plan-time fixed:5 --quiet --report \"$1/bench.html\" >/dev/null && \"$2\" \"$3\" \"$1/bench.html\" --expect bench --screenshot \"$1/bench.png\""
                 ${G} ${R} ${Python3_EXECUTABLE} ${CHECK})
set_tests_properties(report.plan_complex report.bench PROPERTIES LABELS report TIMEOUT 900 SKIP_RETURN_CODE 77)
