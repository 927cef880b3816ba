// The viewer's VTK window: renderers, widgets, callbacks. Everything it draws comes from the
// ViewerModel; the callbacks only change the model and show the result.
#include <cubist/viewer/window.h>

#include <cubist/core/error.h>
#include <cubist/core/srgb.h>
#include <cubist/core/text.h>

#include <vtkActor.h>
#include <vtkCallbackCommand.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkCommand.h>
#include <vtkCubeAxesActor.h>
#include <vtkIdList.h>
#include <vtkImageData.h>
#include <vtkImplicitPlaneRepresentation.h>
#include <vtkImplicitPlaneWidget2.h>
#include <vtkInteractorEventRecorder.h>
#include <vtkInteractorStyleTrackballCamera.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkOutlineSource.h>
#include <vtkPNGWriter.h>
#include <vtkFloatArray.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkProperty2D.h>
#include <vtkRenderWindow.h>
#include <vtkRenderWindowInteractor.h>
#include <vtkRenderer.h>
#include <vtkSliderRepresentation2D.h>
#include <vtkSliderWidget.h>
#include <vtkSmartPointer.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>
#include <vtkTexture.h>
#include <vtkUnsignedCharArray.h>
#include <vtkPointData.h>
#include <vtkWindowToImageFilter.h>
#include <vtkAutoInit.h>

#include <X11/Xlib.h>
#include <cstdlib>
#include <ctime>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <iostream>
#include <sstream>

VTK_MODULE_INIT(vtkRenderingOpenGL2);
VTK_MODULE_INIT(vtkInteractionStyle);
VTK_MODULE_INIT(vtkRenderingFreeType);

namespace cubist::viewer {

namespace {

using Clock = std::chrono::steady_clock;

/// The line c + s dir, s in [-len, len], clipped to the frame [0, W] x [0, H] (Liang-Barsky):
/// false when no part of it is inside, else its ends' parameters.
bool clipToFrame(const solids::Point2& c, const solids::Point2& dir, int W, int H, double len, double& s0, double& s1)
{
    s0 = -len;
    s1 = len;
    const double p[4] = {-dir[0], dir[0], -dir[1], dir[1]};
    const double q[4] = {c[0], W - c[0], c[1], H - c[1]};
    for (int k = 0; k < 4; ++k) {
        if (p[k] == 0) {
            if (q[k] < 0) return false;
        } else if (p[k] < 0) s0 = std::max(s0, q[k] / p[k]);
        else s1 = std::min(s1, q[k] / p[k]);
    }
    return s0 < s1;
}

double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

double median(std::vector<double> v)
{
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

const char* kHelp =
    "cubist view\n"
    "drag the plane: translate along its normal\n"
    "drag the arrow: tilt the normal\n"
    "space  play / pause      . ,  step +1 / -1 frame\n"
    "c  next style            r  time plane at this frame\n"
    "k  record a plane key    K  save keys\n"
    "l  line mode: two clicks in the 2D view = centre, direction\n"
    "   shift-click: move the selected line's centre, ctrl-click: its direction\n"
    "n  new line    [ ]  select line    L  save lines\n"
    "S  save the style file   p  screenshot (PNG)\n"
    "w  worms as polylines    v  cutting surfaces (the lines swept over t; tiles: the kd-tree's cuts)\n"
    "h  this help             q  quit\n"
    "sliders: the style's main keys, time shift, time jitter";

/// encodeSrgb(v, 8) without a pow per value: the code whose interval of linear values holds v,
/// by binary search over the 255 interval ends (the same code but at exact interval ends).
struct Srgb8 {
    float ends[256];
    std::uint8_t start[4097]; ///< the code at linear k / 4096, where the walk up starts
    Srgb8()
    {
        for (int c = 0; c < 255; ++c) ends[c] = float(srgbToLinear((c + 0.5) / 255.0));
        ends[255] = 2; // past every clamped value
        for (int k = 0; k <= 4096; ++k)
            start[k] = std::uint8_t(std::upper_bound(ends, ends + 255, float(k / 4096.0)) - ends);
    }
    std::uint8_t operator()(float v) const
    {
        v = v > 0 ? (v < 1 ? v : 1) : 0;
        int c = start[int(v * 4096.0f)];
        while (v >= ends[c]) ++c; // a few steps at most: codes are denser than 1/4096 only in the darks
        return std::uint8_t(c);
    }
};

/// Key presses reach the viewer here; the trackball's own keys (w, s, e, 3, ...) are off.
class ViewerStyle : public vtkInteractorStyleTrackballCamera {
public:
    static ViewerStyle* New();
    vtkTypeMacro(ViewerStyle, vtkInteractorStyleTrackballCamera);
    std::function<void(const std::string& keysym, char code)> onKey;
    std::function<bool(int x, int y)> onClick; ///< true: the click was the viewer's
    vtkRenderer* view3d = nullptr;

    void OnChar() override
    {
        auto* i = this->Interactor;
        if (onKey) onKey(i->GetKeySym() ? i->GetKeySym() : "", i->GetKeyCode());
    }
    void OnKeyPress() override {}
    void OnLeftButtonDown() override
    {
        const int* p = this->Interactor->GetEventPosition();
        if (onClick && onClick(p[0], p[1])) return;
        this->FindPokedRenderer(p[0], p[1]);
        if (this->CurrentRenderer != view3d) return; // the 2D view does not turn
        vtkInteractorStyleTrackballCamera::OnLeftButtonDown();
    }
    void OnMouseWheelForward() override
    {
        const int* p = this->Interactor->GetEventPosition();
        this->FindPokedRenderer(p[0], p[1]);
        vtkInteractorStyleTrackballCamera::OnMouseWheelForward();
    }
};
vtkStandardNewMacro(ViewerStyle);

} // namespace

struct ViewerWindow::Impl {
    ViewerModel& model;
    WindowOptions opt;
    vtkNew<vtkRenderWindow> window;
    vtkNew<vtkRenderWindowInteractor> interactor;
    vtkNew<ViewerStyle> style;
    vtkNew<vtkRenderer> view3d, view2d;
    vtkNew<vtkImageData> picture;       ///< the stylized image, 8-bit sRGB, rows bottom-up
    /// The 2D view: a quad over the picture's pixels textured with `texture`, the 3D plane's:
    /// one upload of the picture a frame serves both views (a vtkImageActor kept a texture of
    /// its own, uploaded again).
    vtkNew<vtkPolyData> imageQuad;
    vtkNew<vtkActor> imageActor;
    /// The textured plane in the 3D view: a quad whose texture coordinates are the first
    /// input's tile of the picture (all of it but with --with beside or above).
    vtkNew<vtkPolyData> planePoly;
    vtkNew<vtkTexture> texture;
    vtkNew<vtkActor> planeActor;
    vtkNew<vtkOutlineSource> outline;
    vtkNew<vtkActor> outlineActor;
    vtkNew<vtkCubeAxesActor> axes;
    vtkNew<vtkImplicitPlaneRepresentation> planeRep;
    vtkNew<vtkImplicitPlaneWidget2> planeWidget;
    vtkNew<vtkTextActor> help, status;
    vtkNew<vtkActor> wormActor;
    vtkNew<vtkPolyData> lineData;  ///< the cutting lines at the shown frame, in the 2D view
    vtkNew<vtkActor> lineActor, selectedActor;
    vtkNew<vtkPolyData> selectedData;
    vtkNew<vtkPolyData> surfaceData; ///< the cutting lines swept over t, in the 3D view (v)
    vtkNew<vtkActor> surfaceActor;
    vtkNew<vtkPolyData> kdData; ///< the kd-tree's cuts swept over t, in the 3D view (v, tiles)
    vtkNew<vtkActor> kdActor;
    const void* kdShown = nullptr; ///< the solids kdData was made from
    style::StyleKind sliderStyle = style::StyleKind::Paint; ///< the style the sliders are for
    bool sliderDragging = false;
    std::vector<vtkSmartPointer<vtkSliderWidget>> sliders;
    std::vector<std::string> sliderKeys;
    bool playing = false, lineMode = false, dragging = false;
    int shots = 0, shownW = -1, shownH = -1;
    int timer = -1;
    bool quit = false;
    double uploadMs = 0, presentMs = 0, latencyMs = 0;
    double presentCpuMs = 0; ///< the process's CPU time (every thread: llvmpipe's too) in the last present
    std::int64_t windowRenders = 0; ///< vtkRenderWindow::Render calls (its EndEvent), by anyone
    std::int64_t renders = 0;       ///< of them, the viewer's own
    Clock::time_point lastStep = Clock::now();

    Impl(ViewerModel& m, const WindowOptions& o) : model(m), opt(o) {}

    void build()
    {
        const auto& d = model.dims();
        window->SetSize(opt.width, opt.height);
        window->SetOffScreenRendering(opt.offscreen ? 1 : 0);
        window->SetWindowName("cubist view");
        // No multisampling: on Mesa's llvmpipe 8 samples a pixel cost more than the frame's
        // style and draw together; the images are drawn pixel for pixel anyway.
        window->SetMultiSamples(0);
        view3d->SetViewport(0, 0, 0.5, 1);
        view2d->SetViewport(0.5, 0, 1, 1);
        view3d->SetBackground(0.12, 0.12, 0.14);
        view2d->SetBackground(0.05, 0.05, 0.05);
        window->AddRenderer(view3d);
        window->AddRenderer(view2d);
        interactor->SetRenderWindow(window);
        style->view3d = view3d;
        style->SetDefaultRenderer(view3d);
        interactor->SetInteractorStyle(style);

        const double b[6] = {-0.5, d.width - 0.5, -0.5, d.height - 0.5, -0.5, d.depth - 0.5};
        outline->SetBounds(b[0], b[1], b[2], b[3], b[4], b[5]);
        vtkNew<vtkPolyDataMapper> om;
        om->SetInputConnection(outline->GetOutputPort());
        outlineActor->SetMapper(om);
        outlineActor->GetProperty()->SetColor(0.8, 0.8, 0.8);
        view3d->AddActor(outlineActor);
        axes->SetBounds(b[0], b[1], b[2], b[3], b[4], b[5]);
        axes->SetCamera(view3d->GetActiveCamera());
        axes->SetXTitle("x");
        axes->SetYTitle("y");
        axes->SetZTitle("t");
        axes->SetFlyModeToStaticEdges();
        view3d->AddActor(axes);

        picture->SetDimensions(1, 1, 1);
        picture->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
        texture->SetInputData(picture);
        texture->InterpolateOff();
        texture->EdgeClampOn(); // nearest texel at the quads' edges, never the opposite edge's
        {
            vtkNew<vtkPoints> pts;
            pts->SetNumberOfPoints(4);
            for (vtkIdType k = 0; k < 4; ++k) pts->SetPoint(k, 0, 0, 0);
            vtkNew<vtkFloatArray> tc;
            tc->SetNumberOfComponents(2);
            tc->SetNumberOfTuples(4);
            tc->SetName("TCoords");
            const float st[4][2] = {{0, 0}, {1, 0}, {0, 1}, {1, 1}};
            for (vtkIdType k = 0; k < 4; ++k) tc->SetTuple2(k, st[k][0], st[k][1]);
            vtkNew<vtkCellArray> quad;
            const vtkIdType ids[4] = {0, 1, 3, 2};
            quad->InsertNextCell(4, ids);
            imageQuad->SetPoints(pts);
            imageQuad->SetPolys(quad);
            imageQuad->GetPointData()->SetTCoords(tc);
            vtkNew<vtkPolyDataMapper> m;
            m->SetInputData(imageQuad);
            imageActor->SetMapper(m);
            imageActor->SetTexture(texture);
            imageActor->GetProperty()->LightingOff();
            view2d->AddActor(imageActor);
        }
        {
            vtkNew<vtkPoints> pts;
            pts->SetNumberOfPoints(4);
            for (vtkIdType k = 0; k < 4; ++k) pts->SetPoint(k, 0, 0, 0);
            vtkNew<vtkFloatArray> tc;
            tc->SetNumberOfComponents(2);
            tc->SetNumberOfTuples(4);
            tc->SetName("TCoords");
            // the first input's tile: the left half beside, the top half above (rows bottom-up)
            const float s1 = 1.0f / float(model.tilesAcross()), t0 = 1.0f - 1.0f / float(model.tilesDown());
            const float st[4][2] = {{0, t0}, {s1, t0}, {0, 1}, {s1, 1}};
            for (vtkIdType k = 0; k < 4; ++k) tc->SetTuple2(k, st[k][0], st[k][1]);
            vtkNew<vtkCellArray> quad;
            const vtkIdType ids[4] = {0, 1, 3, 2};
            quad->InsertNextCell(4, ids);
            planePoly->SetPoints(pts);
            planePoly->SetPolys(quad);
            planePoly->GetPointData()->SetTCoords(tc);
        }
        vtkNew<vtkPolyDataMapper> pm;
        pm->SetInputData(planePoly);
        planeActor->SetMapper(pm);
        planeActor->SetTexture(texture);
        planeActor->GetProperty()->LightingOff();
        view3d->AddActor(planeActor);

        planeRep->SetPlaceFactor(1.0);
        planeRep->PlaceWidget(const_cast<double*>(b));
        planeRep->SetOutlineTranslation(0);
        planeRep->SetScaleEnabled(0);
        planeRep->SetTubing(0);
        planeRep->GetPlaneProperty()->SetOpacity(0.02);
        planeRep->GetSelectedPlaneProperty()->SetOpacity(0.1);
        planeRep->SetDrawOutline(0);
        // The widget's own plane (white at 2% over the textured plane, 10% while dragged) is not
        // drawn: the textured plane shows where it is, and being the only translucent prop it
        // made every frame of the 3D view take VTK's order-independent translucency pass (about
        // 7 ms of CPU a frame on llvmpipe). It is still grabbed where it is (its picker). It is
        // drawn in the window's first frames (build): VTK 9.1's vtkCubeAxesActor builds its
        // labels completely only in the first render of a process, or in a second pass of the
        // frame (the translucent one); without it, a second window in one process (tests)
        // lost the t axis' labels on two edges.
        planeWidget->SetInteractor(interactor);
        planeWidget->SetRepresentation(planeRep);
        planeWidget->SetDefaultRenderer(view3d);
        planeWidget->SetCurrentRenderer(view3d);
        syncWidget();

        vtkNew<vtkCallbackCommand> moved;
        moved->SetClientData(this);
        moved->SetCallback([](vtkObject*, unsigned long ev, void* self, void*) {
            static_cast<Impl*>(self)->planeMoved(ev == vtkCommand::EndInteractionEvent);
        });
        planeWidget->AddObserver(vtkCommand::InteractionEvent, moved);
        planeWidget->AddObserver(vtkCommand::EndInteractionEvent, moved);

        help->SetInput(kHelp);
        help->GetTextProperty()->SetFontSize(14);
        help->GetTextProperty()->SetColor(1, 1, 0.8);
        help->GetTextProperty()->SetBackgroundColor(0, 0, 0);
        help->GetTextProperty()->SetBackgroundOpacity(0.7);
        help->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
        help->GetPositionCoordinate()->SetValue(0.01, 0.6);
        help->SetVisibility(0);
        view3d->AddViewProp(help);
        status->GetTextProperty()->SetFontSize(13);
        status->GetTextProperty()->SetColor(0.9, 0.9, 0.9);
        status->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
        status->GetPositionCoordinate()->SetValue(0.01, 0.01);
        view2d->AddViewProp(status);

        for (auto* a : {lineActor.Get(), selectedActor.Get()}) {
            vtkNew<vtkPolyDataMapper> m;
            m->SetInputData(a == lineActor.Get() ? lineData.Get() : selectedData.Get());
            a->SetMapper(m);
            a->GetProperty()->SetLineWidth(2);
            a->SetPosition(0, 0, 1); // above the image
            view2d->AddActor(a);
        }
        lineActor->GetProperty()->SetColor(1, 0.9, 0.2);
        selectedActor->GetProperty()->SetColor(1, 0.2, 0.2);

        {
            vtkNew<vtkPolyDataMapper> m;
            m->SetInputData(surfaceData);
            surfaceActor->SetMapper(m);
            surfaceActor->GetProperty()->SetColor(1, 0.85, 0.3);
            surfaceActor->GetProperty()->SetOpacity(0.35);
            surfaceActor->SetVisibility(0);
            view3d->AddActor(surfaceActor);
        }
        {
            vtkNew<vtkPolyDataMapper> m;
            m->SetInputData(kdData);
            kdActor->SetMapper(m);
            kdActor->GetProperty()->SetColor(0.3, 0.85, 1);
            kdActor->GetProperty()->SetOpacity(0.3);
            kdActor->SetVisibility(0);
            view3d->AddActor(kdActor);
        }

        wormActor->GetProperty()->SetColor(1.0, 0.6, 0.2);
        wormActor->SetVisibility(0);
        view3d->AddActor(wormActor);

        style->onKey = [this](const std::string& sym, char code) { key(sym, code); };
        style->onClick = [this](int x, int y) { return click(x, y); };

        vtkNew<vtkCallbackCommand> tick;
        tick->SetClientData(this);
        tick->SetCallback([](vtkObject*, unsigned long, void* self, void*) { static_cast<Impl*>(self)->onTimer(); });
        interactor->AddObserver(vtkCommand::TimerEvent, tick);
        vtkNew<vtkCallbackCommand> rendered;
        rendered->SetClientData(this);
        rendered->SetCallback([](vtkObject*, unsigned long, void* self, void*) { ++static_cast<Impl*>(self)->windowRenders; });
        window->AddObserver(vtkCommand::EndEvent, rendered);

        interactor->Initialize();
        if (opt.background) interactor->CreateRepeatingTimer(15);
        buildSliders();
        refresh(1);
        settle();
        auto* cam = view3d->GetActiveCamera();
        cam->SetFocalPoint((d.width - 1) / 2.0, (d.height - 1) / 2.0, (d.depth - 1) / 2.0);
        cam->SetPosition(d.width * 1.6, -d.height * 1.2, -d.depth * 1.5);
        cam->SetViewUp(0, -1, 0);
        view3d->ResetCamera();
        view3d->ResetCameraClippingRange();
        window->Render();
        planeRep->DrawPlaneOff(); // from now on (see above)
    }

    // --- showing -------------------------------------------------------------------------

    /// The model's image into the picture (8-bit sRGB over black, rows bottom-up for VTK).
    void upload(const Image& img)
    {
        const auto t0 = Clock::now();
        if (img.width != picture->GetDimensions()[0] || img.height != picture->GetDimensions()[1]) {
            picture->SetDimensions(img.width, img.height, 1);
            picture->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
        }
        auto* px = static_cast<unsigned char*>(picture->GetScalarPointer());
        static const Srgb8 encode;
        const int nc = img.numChannels();
        for (int j = 0; j < img.height; ++j) {
            const float* src = img.data.data() + std::size_t(j) * img.width * nc;
            unsigned char* dst = px + std::size_t(img.height - 1 - j) * img.width * 3;
            for (int i = 0; i < img.width; ++i)
                for (int c = 0; c < 3; ++c) dst[i * 3 + c] = encode(src[i * nc + c]);
        }
        picture->Modified();
        // The 2D view: pixel (i, j) covers a square of the full-resolution image.
        const auto& g = model.shownGeometry();
        const auto full = model.geometry(1);
        // with --with the picture holds tilesAcross x tilesDown frames of the lattice
        const double sx = double(full.width) * model.tilesAcross() / std::max(1, img.width),
                     sy = double(full.height) * model.tilesDown() / std::max(1, img.height);
        {
            // whole pixels to their edges: pixel (i, j) covers [i sx - 0.5, (i + 1) sx - 0.5] in x
            auto* pts = imageQuad->GetPoints();
            const double x1 = img.width * sx - 0.5, y1 = img.height * sy - 0.5;
            pts->SetPoint(0, -0.5, -0.5, 0);
            pts->SetPoint(1, x1, -0.5, 0);
            pts->SetPoint(2, -0.5, y1, 0);
            pts->SetPoint(3, x1, y1, 0);
            pts->Modified();
            imageQuad->Modified();
        }
        // The 3D plane: texture coordinate t = 0 at the image's last row.
        const Vec3 U = double(g.width) * g.du, V = double(g.height) * g.dv;
        const Vec3 o = g.origin + V, p1 = g.origin + V + U, p2 = g.origin;
        {
            auto* pts = planePoly->GetPoints();
            const Vec3 p3 = p1 + (p2 - o);
            pts->SetPoint(0, o.x, o.y, o.z);
            pts->SetPoint(1, p1.x, p1.y, p1.z);
            pts->SetPoint(2, p2.x, p2.y, p2.z);
            pts->SetPoint(3, p3.x, p3.y, p3.z);
            pts->Modified();
            planePoly->Modified();
        }
        if (full.width != shownW || full.height != shownH) {
            shownW = full.width;
            shownH = full.height;
            fit2d();
        }
        uploadMs = msSince(t0);
    }

    void fit2d()
    {
        auto* cam = view2d->GetActiveCamera();
        cam->ParallelProjectionOn();
        const double W = double(shownW) * model.tilesAcross(), H = double(shownH) * model.tilesDown();
        const double cx = (W - 1) / 2.0, cy = (H - 1) / 2.0;
        cam->SetFocalPoint(cx, cy, 0);
        cam->SetPosition(cx, cy, 1000);
        cam->SetViewUp(0, 1, 0);
        const int* size = window->GetSize();
        const double aspect = (0.5 * size[0]) / std::max(1, size[1]);
        cam->SetParallelScale(0.52 * std::max(H, W / aspect));
        view2d->ResetCameraClippingRange();
    }

    /// The cutting lines at the frame shown, in the 2D view's world (pixel centres at
    /// integers, rows bottom-up): yellow, the selected one red. On a time plane only.
    void showLines()
    {
        for (auto* pd : {lineData.Get(), selectedData.Get()}) {
            vtkNew<vtkPoints> pts;
            vtkNew<vtkCellArray> cells;
            pd->SetPoints(pts);
            pd->SetLines(cells);
        }
        const auto& g = model.shownGeometry();
        const bool timePlane = g.du.z == 0 && g.dv.z == 0;
        const auto& d = model.dims();
        if (timePlane && shownH > 0) {
            const double t = g.origin.z, len = std::hypot(double(d.width), double(d.height));
            for (std::size_t i = 0; i < model.lines().size(); ++i) {
                solids::Point2 c, dir;
                model.lines()[i].at(t, c, dir);
                auto* pd = int(i) == model.selectedLine() ? selectedData.Get() : lineData.Get();
                // frame coordinates (pixel centres at +0.5) to the view's world
                double s0, s1;
                if (!clipToFrame(c, dir, d.width, d.height, len, s0, s1)) continue;
                // over each input's tile (--with beside or above: both draw the same lines)
                for (int tx = 0; tx < model.tilesAcross(); ++tx)
                    for (int ty = 0; ty < model.tilesDown(); ++ty) {
                        auto wx = [&](double x) { return x - 0.5 + tx * shownW; };
                        auto wy = [&](double y) { return (model.tilesDown() - ty) * shownH - 0.5 - y; };
                        const vtkIdType a = pd->GetPoints()->InsertNextPoint(wx(c[0] + s0 * dir[0]), wy(c[1] + s0 * dir[1]), 0);
                        const vtkIdType b = pd->GetPoints()->InsertNextPoint(wx(c[0] + s1 * dir[0]), wy(c[1] + s1 * dir[1]), 0);
                        const vtkIdType ids[2] = {a, b};
                        pd->GetLines()->InsertNextCell(2, ids);
                    }
            }
        }
        for (auto* pd : {lineData.Get(), selectedData.Get()}) pd->Modified();
    }

    /// Each cutting line's segment inside the frame at every frame, joined into a ribbon from
    /// one frame to the next: the swept surfaces that cut the cube into shards.
    void showSurfaces()
    {
        vtkNew<vtkPoints> pts;
        vtkNew<vtkCellArray> quads;
        const auto& d = model.dims();
        const double len = std::hypot(double(d.width), double(d.height));
        for (const auto& line : model.lines()) {
            vtkIdType prev[2] = {-1, -1};
            for (int t = 0; t < d.depth; ++t) {
                solids::Point2 c, dir;
                line.at(t, c, dir);
                double s0, s1;
                if (!clipToFrame(c, dir, d.width, d.height, len, s0, s1)) {
                    prev[0] = prev[1] = -1;
                    continue;
                }
                // frame coordinates to index space: pixel centres at +0.5
                const vtkIdType a = pts->InsertNextPoint(c[0] + s0 * dir[0] - 0.5, c[1] + s0 * dir[1] - 0.5, t);
                const vtkIdType b = pts->InsertNextPoint(c[0] + s1 * dir[0] - 0.5, c[1] + s1 * dir[1] - 0.5, t);
                if (prev[0] >= 0) {
                    const vtkIdType quad[4] = {prev[0], prev[1], b, a};
                    quads->InsertNextCell(4, quad);
                }
                prev[0] = a;
                prev[1] = b;
            }
        }
        surfaceData->SetPoints(pts);
        surfaceData->SetPolys(quads);
        surfaceData->Modified();
    }

    /// The kd-tree's cuts as swept surfaces, as `grow --vtp` writes them (output::writeSolidsVtp):
    /// for each cell with a cut, the cut's segment across the cell at every frame of its
    /// interval, joined into a ribbon of quads. Empty when the style's solids hold no kd cells.
    void showKdCuts()
    {
        const auto s = model.solids();
        if (s.get() == kdShown && kdData->GetPoints()) return;
        kdShown = s.get();
        vtkNew<vtkPoints> pts;
        pts->SetDataTypeToDouble();
        vtkNew<vtkCellArray> quads;
        if (s)
            for (const auto& c : *s) {
                if (c.kind != solids::SolidKind::KdCell || !c.hasTrack("cut")) continue;
                // the cut's axis alternates with the depth: x at even depths, y at odd (id: heap order)
                const int axis = int(std::log2(double(c.id))) % 2;
                const auto &x0 = c.track("x0"), &y0 = c.track("y0"), &x1 = c.track("x1"), &y1 = c.track("y1");
                const auto& cut = c.track("cut");
                vtkIdType prev[2] = {-1, -1};
                for (int t = int(c.t0); t <= int(c.t1); ++t) {
                    const double v = cut.at(t);
                    vtkIdType q[2];
                    if (axis == 0) {
                        q[0] = pts->InsertNextPoint(v, y0.at(t), t);
                        q[1] = pts->InsertNextPoint(v, y1.at(t), t);
                    } else {
                        q[0] = pts->InsertNextPoint(x0.at(t), v, t);
                        q[1] = pts->InsertNextPoint(x1.at(t), v, t);
                    }
                    if (prev[0] >= 0) {
                        const vtkIdType quad[4] = {prev[0], prev[1], q[1], q[0]};
                        quads->InsertNextCell(4, quad);
                    }
                    prev[0] = q[0];
                    prev[1] = q[1];
                }
            }
        kdData->SetPoints(pts);
        kdData->SetPolys(quads);
        kdData->Modified();
    }

    void showStatus()
    {
        showLines();
        if (surfaceActor->GetVisibility()) {
            showSurfaces();
            showKdCuts();
        }
        std::ostringstream s;
        const auto& p = model.plane();
        s << style::toString(model.style()) << "  frame " << model.frame() << "/" << model.dims().depth - 1
          << "  plane (" << p.center.x << ", " << p.center.y << ", " << p.center.z << ") n (" << p.normal.x << ", "
          << p.normal.y << ", " << p.normal.z << ")" << (playing ? "  playing" : "") << (lineMode ? "  LINES" : "")
          << "\n" << model.lines().size() << " lines, " << model.keyCount() << " keys";
        const auto t = model.lastTimes();
        s << "  style " << std::lround(t.styleMs) << " ms, draw " << std::lround(t.drawMs) << " ms";
        if (!model.message().empty()) s << "\n" << model.message();
        status->SetInput(s.str().c_str());
    }

    void render()
    {
        ++renders;
        const auto t0 = Clock::now();
        timespec c0{}, c1{};
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c0);
        window->Render();
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c1);
        presentCpuMs = double(c1.tv_sec - c0.tv_sec) * 1e3 + double(c1.tv_nsec - c0.tv_nsec) * 1e-6;
        presentMs = msSince(t0);
    }

    /// `present` false: from a widget's InteractionEvent or EndInteractionEvent, after which
    /// the widget renders the window itself (vtkImplicitPlaneWidget2 and vtkSliderWidget call
    /// Render() right after invoking them): rendering here too drew every drag event twice.
    void refresh(double scale, bool present = true)
    {
        if (opt.background) {
            model.requestFrame(scale);
            showStatus();
            if (present) render(); // the widget where it is now; the image follows when drawn
            return;
        }
        try {
            upload(model.render(scale));
        } catch (const Error& e) {
            say(std::string("could not draw: ") + e.what());
        }
        showStatus();
        if (present) render();
    }

    /// Background: shows a finished frame if there is one.
    bool take()
    {
        double ms = 0;
        const auto t = model.takeFrame(&ms);
        if (t == ViewerModel::Taken::Nothing) return false;
        if (t == ViewerModel::Taken::Frame) latencyMs = ms;
        absorb(t);
        return true;
    }

    /// After takeFrame: a frame shown; a failure said, and when it brought the style before
    /// back (one that could not be made), its sliders and a frame of it asked for.
    void absorb(ViewerModel::Taken t)
    {
        if (t == ViewerModel::Taken::Failed && model.style() != sliderStyle) {
            buildSliders();
            model.requestFrame(1);
        } else if (!sliderDragging && slidersDiffer()) {
            buildSliders(); // a range that followed the scene built (a ring shrunk to the clip)
        }
        if (t == ViewerModel::Taken::Failed) std::cerr << "cubist view: " << printable(model.message()) << "\n";
        upload(model.image());
        showStatus();
        render();
    }

    void settle()
    {
        if (!opt.background) return;
        if (model.waitIdle() == ViewerModel::Taken::Failed) {
            absorb(ViewerModel::Taken::Failed); // may ask for a frame of the style before
            model.waitIdle();
        }
        if (!sliderDragging && slidersDiffer()) buildSliders();
        upload(model.image());
        showStatus();
        render();
    }

    bool slidersDiffer()
    {
        const auto list = model.sliders();
        if (list.size() != sliders.size()) return true;
        for (std::size_t k = 0; k < list.size(); ++k) {
            auto* rep = static_cast<vtkSliderRepresentation*>(sliders[k]->GetRepresentation());
            if (list[k].key != sliderKeys[k] || list[k].min != rep->GetMinimumValue() || list[k].max != rep->GetMaximumValue())
                return true;
        }
        return false;
    }

    void say(const std::string& m)
    {
        std::cerr << "cubist view: " << printable(m) << "\n";
        status->SetInput(m.c_str());
    }

    void syncWidget()
    {
        const auto& p = model.plane();
        planeRep->SetOrigin(p.center.x, p.center.y, p.center.z);
        planeRep->SetNormal(p.normal.x, p.normal.y, p.normal.z);
        planeWidget->On();
    }

    void planeMoved(bool end)
    {
        double o[3], n[3];
        planeRep->GetOrigin(o);
        planeRep->GetNormal(n);
        try {
            model.setPlane({o[0], o[1], o[2]}, {n[0], n[1], n[2]});
        } catch (const Error& e) {
            say(e.what());
        }
        refresh(end ? 1.0 : opt.dragScale, false); // the widget renders next
    }

    // --- sliders -------------------------------------------------------------------------

    void buildSliders()
    {
        for (auto& s : sliders) s->Off();
        sliders.clear();
        sliderKeys.clear();
        sliderStyle = model.style();
        const auto list = model.sliders();
        for (std::size_t k = 0; k < list.size(); ++k) {
            const auto& sl = list[k];
            vtkNew<vtkSliderRepresentation2D> rep;
            rep->SetMinimumValue(sl.min);
            rep->SetMaximumValue(sl.max);
            double v = 0;
            try {
                v = model.param(sl.key);
            } catch (const Error&) {
            }
            rep->SetValue(std::clamp(v, sl.min, sl.max));
            rep->SetTitleText(sl.key.c_str());
            const double y = 0.06 + 0.075 * double(k);
            rep->GetPoint1Coordinate()->SetCoordinateSystemToNormalizedDisplay();
            rep->GetPoint1Coordinate()->SetValue(0.02, y);
            rep->GetPoint2Coordinate()->SetCoordinateSystemToNormalizedDisplay();
            rep->GetPoint2Coordinate()->SetValue(0.22, y);
            rep->SetSliderLength(0.02);
            rep->SetSliderWidth(0.025);
            rep->SetEndCapLength(0.005);
            rep->SetTubeWidth(0.006);
            rep->SetTitleHeight(0.018);
            rep->SetLabelHeight(0.018);
            rep->GetTitleProperty()->SetShadow(0);
            rep->GetLabelProperty()->SetShadow(0);
            vtkSmartPointer<vtkSliderWidget> w = vtkSmartPointer<vtkSliderWidget>::New();
            w->SetInteractor(interactor);
            w->SetRepresentation(rep);
            w->SetDefaultRenderer(view3d);
            w->SetCurrentRenderer(view3d);
            w->SetAnimationModeToJump();
            vtkNew<vtkCallbackCommand> cb;
            cb->SetClientData(this);
            cb->SetCallback([](vtkObject* caller, unsigned long ev, void* self, void*) {
                static_cast<Impl*>(self)->sliderMoved(static_cast<vtkSliderWidget*>(caller),
                                                      ev == vtkCommand::EndInteractionEvent);
            });
            w->AddObserver(vtkCommand::InteractionEvent, cb);
            w->AddObserver(vtkCommand::EndInteractionEvent, cb);
            w->On();
            sliders.push_back(w);
            sliderKeys.push_back(sl.key);
        }
    }

    void sliderMoved(vtkSliderWidget* w, bool end)
    {
        const auto it = std::find(sliders.begin(), sliders.end(), w);
        if (it == sliders.end()) return;
        const std::string& key = sliderKeys[std::size_t(it - sliders.begin())];
        const double v = static_cast<vtkSliderRepresentation*>(w->GetRepresentation())->GetValue();
        sliderDragging = !end;
        try {
            model.setParam(key, v);
        } catch (const Error& e) {
            say(e.what());
            return;
        }
        refresh(end ? 1.0 : opt.dragScale, false); // the widget renders next
    }

    // --- worms ---------------------------------------------------------------------------

    void showWorms(bool on)
    {
        if (!on) {
            wormActor->SetVisibility(0);
            return;
        }
        const auto s = model.solids();
        vtkNew<vtkPoints> pts;
        vtkNew<vtkCellArray> cells;
        if (s)
            for (const auto& w : *s) {
                if (w.kind != solids::SolidKind::Worm || !w.hasTrack("x") || !w.hasTrack("y")) continue;
                const auto& x = w.track("x");
                const auto& y = w.track("y");
                std::vector<vtkIdType> ids;
                for (double t = w.t0; t <= w.t1 + 1e-9; t += 1.0)
                    ids.push_back(pts->InsertNextPoint(x.at(t), y.at(t), t));
                if (ids.size() >= 2) cells->InsertNextCell(vtkIdType(ids.size()), ids.data());
            }
        vtkNew<vtkPolyData> pd;
        pd->SetPoints(pts);
        pd->SetLines(cells);
        vtkNew<vtkPolyDataMapper> m;
        m->SetInputData(pd);
        wormActor->SetMapper(m);
        wormActor->SetVisibility(1);
    }

    // --- input ---------------------------------------------------------------------------

    /// A left click: in line mode, in the 2D view, a cutting-line click at the pixel under it.
    bool click(int x, int y)
    {
        if (!lineMode) return false;
        if (interactor->FindPokedRenderer(x, y) != view2d) return false;
        view2d->SetDisplayPoint(x, y, 0);
        view2d->DisplayToWorld();
        const double* w = view2d->GetWorldPoint();
        const double hw = w[3] != 0 ? w[3] : 1;
        const double wx = w[0] / hw, wy = w[1] / hw;
        // world (x, y) of the full-resolution image: pixel centres at integers, rows bottom-up
        const auto& g = model.shownGeometry();
        // a click on either input's tile (--with) is the same point of the plane
        const double fx = wx + 0.5, fy = double(model.tilesDown()) * shownH - 0.5 - wy;
        const auto inTile = [](double f, double size, int tiles) {
            return tiles > 1 && f >= size ? f - size * std::min(double(tiles - 1), std::floor(f / size)) : f;
        };
        const double u = inTile(fx, shownW, model.tilesAcross()) / shownW * g.width,
                     v = inTile(fy, shownH, model.tilesDown()) / shownH * g.height;
        // shift: move the selected line's centre only; control: its direction only
        if (interactor->GetShiftKey()) model.moveLine(u, v, true);
        else if (interactor->GetControlKey()) model.moveLine(u, v, false);
        else model.clickLine(u, v);
        refresh(1);
        return true;
    }

    void key(const std::string& sym, char code)
    {
        try {
            if (sym == "space") {
                playing = !playing;
                if (playing && timer < 0 && !opt.background) timer = interactor->CreateRepeatingTimer(40);
            } else if (sym == "period" || sym == "Right" || code == '.') {
                step(1);
                return;
            } else if (sym == "comma" || sym == "Left" || code == ',') {
                step(-1);
                return;
            } else if (code == 'c') {
                model.cycleStyle();
                buildSliders();
            } else if (code == 'r') {
                model.resetPlane();
                syncWidget();
            } else if (code == 'h') {
                help->SetVisibility(!help->GetVisibility());
            } else if (code == 'k') {
                settle();
                model.addKey();
            } else if (code == 'K') {
                model.saveKeys(model.options().saveKeys);
                say("wrote " + model.options().saveKeys);
            } else if (code == 'l') {
                lineMode = !lineMode;
            } else if (code == 'n') {
                lineMode = true;
                model.newLine();
            } else if (code == '[' || code == ']') {
                model.selectLine(model.selectedLine() + (code == ']' ? 1 : -1));
            } else if (code == 'L') {
                model.saveLines(model.options().saveLines);
                say("wrote " + model.options().saveLines);
            } else if (code == 'S') {
                model.saveParams(model.options().saveParams);
                say("wrote " + model.options().saveParams);
            } else if (code == 'v') {
                const int on = !surfaceActor->GetVisibility();
                surfaceActor->SetVisibility(on);
                kdActor->SetVisibility(on);
            } else if (code == 'w') {
                showWorms(!wormActor->GetVisibility());
            } else if (code == 'p') {
                settle();
                char name[4096];
                std::snprintf(name, sizeof name, opt.screenshot.c_str(), shots++);
                screenshot(name);
                say(std::string("wrote ") + name);
            } else if (code == 'q' || sym == "Escape") {
                quit = true;
                interactor->TerminateApp();
                return;
            } else {
                return;
            }
        } catch (const Error& e) {
            say(e.what());
            render();
            return;
        }
        refresh(1);
    }

    void step(int frames)
    {
        model.step(frames);
        syncWidget();
        refresh(1);
    }

    void onTimer()
    {
        if (opt.background) {
            take();
            // play no faster than frames are drawn: the next step once the last is shown
            const auto s = model.asyncStats();
            if (playing && s.drawn + s.dropped + s.cancelled + s.failed >= s.requested && msSince(lastStep) >= 40) {
                lastStep = Clock::now();
                step(1);
            }
            return;
        }
        if (playing) step(1);
    }

    void screenshot(const std::string& path)
    {
        window->Render();
        vtkNew<vtkWindowToImageFilter> grab;
        grab->SetInput(window);
        grab->ReadFrontBufferOff();
        grab->Update();
        vtkNew<vtkPNGWriter> png;
        png->SetFileName(path.c_str());
        png->SetInputConnection(grab->GetOutputPort());
        png->Write();
    }
};

void checkDisplay()
{
    const char* name = std::getenv("DISPLAY");
    if (!name || !*name)
        throw ValueError("view: no display ($DISPLAY is not set; expected an X display: run under xvfb-run -a, "
                         "or --benchmark under xvfb-run)");
    Display* d = XOpenDisplay(nullptr);
    if (!d) throw ValueError(std::string("view: cannot open the X display ") + printable(name) + " (expected a running X server)");
    XCloseDisplay(d);
}

ViewerWindow::ViewerWindow(ViewerModel& m, const WindowOptions& o) : mImpl(std::make_unique<Impl>(m, o))
{
    mImpl->build();
}

ViewerWindow::~ViewerWindow()
{
    if (mImpl) {
        for (auto& s : mImpl->sliders) s->Off();
        mImpl->planeWidget->Off();
        mImpl->window->Finalize();
    }
}

void ViewerWindow::run()
{
    mImpl->interactor->Start();
}

void ViewerWindow::playEvents(const std::string& log)
{
    vtkNew<vtkInteractorEventRecorder> rec;
    rec->SetInteractor(mImpl->interactor);
    rec->ReadFromInputStringOn();
    rec->SetInputString(log.c_str());
    rec->On();
    rec->Play();
    rec->Off();
}

void ViewerWindow::refresh(double scale)
{
    mImpl->syncWidget(); // the model's plane may have been set directly
    mImpl->refresh(scale);
}
void ViewerWindow::settle() { mImpl->settle(); }
double ViewerWindow::lastLatencyMs() const { return mImpl->latencyMs; }
void ViewerWindow::screenshot(const std::string& path) { mImpl->screenshot(path); }

std::array<double, 2> ViewerWindow::displayOf3d(Vec3 p)
{
    auto* r = mImpl->view3d.Get();
    r->SetWorldPoint(p.x, p.y, p.z, 1);
    r->WorldToDisplay();
    const double* d = r->GetDisplayPoint();
    return {d[0], d[1]};
}

std::array<double, 2> ViewerWindow::displayOf2d(double u, double v)
{
    auto* r = mImpl->view2d.Get();
    // the first input's tile: the top left one (--with)
    const double wx = u - 0.5, wy = double(mImpl->model.tilesDown()) * mImpl->shownH - 0.5 - v;
    r->SetWorldPoint(wx, wy, 0, 1);
    r->WorldToDisplay();
    const double* d = r->GetDisplayPoint();
    return {d[0], d[1]};
}

std::array<double, 2> ViewerWindow::sliderDisplay(int k, double value)
{
    auto* rep = static_cast<vtkSliderRepresentation2D*>(mImpl->sliders.at(std::size_t(k))->GetRepresentation());
    auto* r = mImpl->view3d.Get();
    const double* a = rep->GetPoint1Coordinate()->GetComputedDoubleDisplayValue(r);
    const double ax = a[0], ay = a[1];
    const double* b = rep->GetPoint2Coordinate()->GetComputedDoubleDisplayValue(r);
    const double bx = b[0], by = b[1];
    // the slider runs between the end caps
    const double len = std::hypot(bx - ax, by - ay);
    const double cap = rep->GetEndCapLength() * len, slider = rep->GetSliderLength() * len;
    const double f = (value - rep->GetMinimumValue()) / (rep->GetMaximumValue() - rep->GetMinimumValue());
    const double s0 = cap + slider / 2, s1 = len - cap - slider / 2;
    const double s = s0 + f * (s1 - s0);
    return {ax + s / len * (bx - ax), ay + s / len * (by - ay)};
}

Vec3 ViewerWindow::normalTip() const
{
    // vtkImplicitPlaneRepresentation draws the arrow to origin + 0.3 * diagonal * normal
    const auto& d = mImpl->model.dims();
    const double diag = std::sqrt(double(d.width) * d.width + double(d.height) * d.height + double(d.depth) * d.depth);
    const auto& p = mImpl->model.plane();
    return p.center + (0.3 * diag) * p.normal;
}

std::vector<std::string> ViewerWindow::sliderKeys() const { return mImpl->sliderKeys; }
std::vector<std::array<Vec3, 4>> ViewerWindow::kdSurfaceQuads() const
{
    std::vector<std::array<Vec3, 4>> out;
    auto* pd = mImpl->kdData.Get();
    if (!mImpl->kdActor->GetVisibility() || !pd->GetPolys()) return out;
    vtkNew<vtkIdList> ids;
    auto* polys = pd->GetPolys();
    polys->InitTraversal();
    while (polys->GetNextCell(ids)) {
        if (ids->GetNumberOfIds() != 4) continue;
        std::array<Vec3, 4> q;
        for (int k = 0; k < 4; ++k) {
            double p[3];
            pd->GetPoint(ids->GetId(k), p);
            q[std::size_t(k)] = {p[0], p[1], p[2]};
        }
        out.push_back(q);
    }
    return out;
}

bool ViewerWindow::helpShown() const { return mImpl->help->GetVisibility() != 0; }
bool ViewerWindow::lineMode() const { return mImpl->lineMode; }
std::int64_t ViewerWindow::windowRenders() const { return mImpl->windowRenders; }
std::array<int, 2> ViewerWindow::pictureSize() const
{
    const int* d = mImpl->picture->GetDimensions();
    return {d[0], d[1]};
}
bool ViewerWindow::playing() const { return mImpl->playing; }

BenchReport ViewerWindow::benchmark(int frames, bool oblique)
{
    auto& m = mImpl->model;
    const auto& d = m.dims();
    std::vector<double> st, dr, up, pr, tot, off, drag, prims, cpu;
    BenchReport r;
    for (int i = 0; i < frames; ++i) {
        const double t = d.depth > 1 ? std::fmod(double(i), double(d.depth)) : 0;
        if (oblique) {
            const double a = 0.3 + 0.2 * std::sin(i * 0.1);
            m.setPlane({(d.width - 1) / 2.0, (d.height - 1) / 2.0, std::min(t, d.depth - 1.0)},
                       {0, std::sin(a), std::cos(a)});
        } else {
            m.setPlane({(d.width - 1) / 2.0, (d.height - 1) / 2.0, std::min(t, d.depth - 1.0)}, {0, 0, 1});
        }
        mImpl->syncWidget();
        // The first of the two on a new plane may read its frames (shards, mosaic): who goes
        // first alternates, so that both medians see the same mix.
        if (i % 2) off.push_back(m.renderOffline(1));
        const auto t0 = Clock::now();
        mImpl->upload(m.render(1));
        mImpl->render();
        tot.push_back(msSince(t0));
        if (i % 2 == 0) off.push_back(m.renderOffline(1));
        prims.push_back(double(m.primitives()));
        st.push_back(m.lastTimes().styleMs);
        dr.push_back(m.lastTimes().drawMs);
        up.push_back(mImpl->uploadMs);
        pr.push_back(mImpl->presentMs);
        cpu.push_back(mImpl->presentCpuMs);
        r.width = m.image().width;
        r.height = m.image().height;
        if (mImpl->opt.dragScale < 1) {
            m.render(mImpl->opt.dragScale);
            drag.push_back(m.lastTimes().styleMs + m.lastTimes().drawMs);
            r.dragWidth = m.image().width;
        }
    }
    r.dragMs = median(drag);
    r.primitives = std::size_t(std::lround(median(prims)));
    r.frames = frames;
    r.styleMs = median(st);
    r.drawMs = median(dr);
    r.uploadMs = median(up);
    r.presentMs = median(pr);
    r.presentCpuMs = median(cpu);
    r.totalMs = median(tot);
    r.offlineMs = median(off);
    return r;
}

} // namespace cubist::viewer
