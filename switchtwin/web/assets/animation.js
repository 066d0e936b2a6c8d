// Plotly rejects a running animation's promise, with no reason, when the Pause
// button (or a new run) interrupts it; the button does not catch it.  Such a
// rejection is the animation stopping as asked, not an error: keep it quiet.
// Every other unhandled rejection is reported as usual.
window.addEventListener("unhandledrejection", function (event) {
    if (event.reason === undefined) {
        event.preventDefault();
    }
});
