use crate::helpers::{INDEX_HTML, problem, spawn_app};

#[tokio::test]
async fn root_and_unknown_pages_serve_the_frontend() {
    let app = spawn_app().await;

    for path in ["/", "/pumps/SN-1"] {
        let response = app.get(path).await;
        assert_eq!(response.status().as_u16(), 200, "{path}");
        assert_eq!(response.text().await.unwrap(), INDEX_HTML, "{path}");
    }
}

#[tokio::test]
async fn unknown_api_path_is_a_problem_404() {
    let app = spawn_app().await;

    problem(app.get("/api/nope").await, 404).await;
}
